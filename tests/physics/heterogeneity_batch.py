"""Logs for the along-the-lane heterogeneity test: even soil and soil varying
as a random field, from the independent simulator, on four machines.

Each log is one machine (``paper``, ``paper_low``, ``heavy`` or ``light``,
:func:`honesty_batch.machine_file`) departing from its file (masses and
``m0r`` within one tolerance, ``k2`` and ``k3`` +-15 %, sensor gains +-3 %),
with its sensors' noise (0.05-0.5 m/s^2) and, in half the logs of each
machine, the phase pulse. Its passes run over lanes of :data:`LANE_M` at
2-6 km/h (the steady part lasts the lane over the speed) on soil of
1e7-5e7 N/m, zeta 0.08-0.3, unilateral contact, at 1.6-2.2 times
``omega_n3`` where the steady soil force stays within
:data:`MAX_FORCE_OF_LOAD` of the static load (no lift-off in steady
operation). A pass's soil is even (no gradient, spot or field) or a random
field of log-RMS ``field_sd`` (:data:`LEVELS`) correlated over 3-10 m of
travel: ``field_corr_s`` = metres over the speed.

The calibration batches (``benchmarks/heterogeneity_calibration.py``) and
the held-out one (``test_heterogeneity_held_out.py``) are this plan drawn
from different seeds.
"""

from __future__ import annotations

import math

import numpy as np

from . import independent as ind
from .honesty_batch import LogPlan, PassPlan, machine_file

KINDS = ("paper", "heavy", "light", "paper_low")
#: field_sd of the passes of a log, in order: even soil, 5 % and 10 % RMS
LEVELS = (0.0, 0.05, 0.10, 0.0, 0.05, 0.10, 0.0, 0.05, 0.10)
#: lane length (m), uniform
LANE_M = (20.0, 40.0)
SPEED_KMH = (2.0, 6.0)
CORR_M = (3.0, 10.0)
#: largest steady soil force amplitude over the static drum load
MAX_FORCE_OF_LOAD = 0.8
#: the batches that set the threshold (9413 was first drawn as a held-out
#: batch, and its light roller's false alarms reshaped the threshold: it is
#: calibration now), the benchmark's held-out one (5171: seen while the
#: threshold's drift term was set, so not quite unseen) and the test's,
#: drawn after the threshold was fixed
CALIBRATION_SEEDS = (2807, 9413)
HELD_OUT_SEED = 5171
TEST_SEED = 6389
N_LOGS = 12


def soil_force_of_load(roller: ind.TrueRoller, k1: float, zeta: float, omega: float) -> float:
    """The linear steady soil force amplitude over the static drum load at
    ``omega`` (rad/s), from the written-out 3-DOF equations."""
    r = roller
    c1 = 2.0 * zeta * math.sqrt(k1 * r.m1)
    M = np.array([[r.m1, 0, 0], [0, r.m2, r.m23], [0, r.m23, r.m3]], float)
    K = np.array([[k1 + r.k2, -r.k2, r.a * r.k2],
                  [-r.k2, r.k2 + r.k3, -r.a * r.k2 + r.b * r.k3],
                  [r.a * r.k2, -r.a * r.k2 + r.b * r.k3, r.a**2 * r.k2 + r.b**2 * r.k3]])
    C = np.array([[c1 + r.c2, -r.c2, r.a * r.c2],
                  [-r.c2, r.c2 + r.c3, -r.a * r.c2 + r.b * r.c3],
                  [r.a * r.c2, -r.a * r.c2 + r.b * r.c3, r.a**2 * r.c2 + r.b**2 * r.c3]])
    x = np.linalg.solve(K - omega**2 * M + 1j * omega * C,
                        np.array([r.m0r * omega**2, 0.0, 0.0]))
    return float(abs((k1 + 1j * omega * c1) * x[0]) / r.static_drum_load_n)


def _factors(rng, kind: str) -> dict:
    m = machine_file(kind)
    fac = {short: float(np.clip(rng.normal(1.0, m.tolerance(key)), 1 - 2 * m.tolerance(key),
                                1 + 2 * m.tolerance(key)))
           for short, key in (("m1", "m1_kg"), ("m2", "m2_kg"), ("m0r", "m0r_kgm"))}
    fac.update(k2=float(rng.uniform(0.85, 1.15)), k3=float(rng.uniform(0.85, 1.15)))
    return fac


def _pass(rng, roller: ind.TrueRoller, sd: float, field_seed: int) -> PassPlan:
    """One pass on soil that keeps contact in steady operation (drawn again
    until it does)."""
    while True:
        k1 = float(np.exp(rng.uniform(math.log(1e7), math.log(5e7))))
        zeta = float(rng.uniform(0.08, 0.3))
        w_op = float(rng.uniform(1.6, 2.2)) * roller.omega_n3(k1)
        if soil_force_of_load(roller, k1, zeta, w_op) * math.exp(2.5 * sd) \
                <= MAX_FORCE_OF_LOAD:
            break
    v = float(rng.uniform(*SPEED_KMH)) / 3.6
    lane = float(rng.uniform(*LANE_M))
    extra = ()
    if sd:
        corr_m = float(rng.uniform(*CORR_M))
        extra = (("field_sd", sd), ("field_corr_s", corr_m / v), ("field_seed", field_seed))
    return PassPlan(k1, zeta, w_op, float(rng.uniform(3.0, 5.0)), float(rng.uniform(3.0, 5.0)),
                    t_steady=round(lane / v, 1), soil_extra=extra)


def hetero_plans(seed: int, n_logs: int, prefix: str) -> list[LogPlan]:
    """``n_logs`` logs (machines in turn, :data:`KINDS`) of ``len(LEVELS)``
    passes each, drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    plans = []
    for i in range(n_logs):
        kind = KINDS[i % len(KINDS)]
        fac = _factors(rng, kind)
        roller = ind.TrueRoller.of(machine_file(kind), **fac)
        passes = tuple(_pass(rng, roller, sd, seed * 100 + 10 * i + j)
                       for j, sd in enumerate(LEVELS))
        pulse = (i + i // len(KINDS)) % 2 == 1  # each machine with and without
        plans.append(LogPlan(f"{prefix}{i:02d}-{kind}", kind, fac,
                             float(rng.uniform(0.97, 1.03)), float(rng.uniform(0.97, 1.03)),
                             passes, drum_noise=float(rng.uniform(0.05, 0.5)),
                             lag_s=float(rng.uniform(0.02, 0.06)), seed=seed + i,
                             pulse_jitter_s=10e-6 if pulse else math.nan))
    return plans


def pass_level(truth: dict) -> float:
    """The pass's field_sd (0: even soil)."""
    return float(dict(truth["plan"]["soil_extra"]).get("field_sd", 0.0))


def pass_figures(truth: dict) -> dict:
    """The pass's speed-free description: field_sd, correlation time (s) and
    the soil's own log-RMS about its median over the steady part."""
    extra = dict(truth["plan"]["soil_extra"])
    t = np.asarray(truth["track_t_s"])
    k = np.log(np.asarray(truth["track_k1"]))
    return {"field_sd": float(extra.get("field_sd", 0.0)),
            "corr_s": float(extra.get("field_corr_s", math.nan)),
            "steady_s": float(truth["plan"]["t_steady"]),
            "soil_rms": float(np.sqrt(np.mean((k - np.median(k)) ** 2))) if t.size else 0.0}

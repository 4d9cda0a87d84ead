"""k1 intervals on a batch no threshold was set on: ``ok`` passes from the
independent simulator, drawn with seeds no earlier batch used, on four
machine files (the paper's at both amplitudes, a 4.5 t and a 1.2 t single
drum), with the departures the fit's priors were tuned on and beyond them.

The robustness (seed 2026), calibration, honesty and beyond-priors (4711)
batches set the fit's thresholds and were judged on themselves; this batch
judges them out of sample. Departures, drawn per log (one machine, its
sensors) and per pass:

| departure | range |
|---|---|
| masses, k2, k3, m0r, c2, c3, drum and frame gain | each uniform within +-z of its default 1-sigma, z drawn per log in the band 0.3-1, 1-1.5 or 1.5-2, one key at +-z (as ``test_k1_beyond_priors``) |
| vibrating mass | in half the logs, 0-10 % above the true drum per pass |
| phase pulse | in half the logs, 10 us jitter and 0-1 ms late, undeclared; one pass in six marked inside its steady part |
| amplitude setting | the paper roller declares 2.0 and 1.0 kg m, the light one 0.8 and 0.4, and both run at the low one; half the heavy ones declare 4.5 and 2.25 and run at 2.25; logged in every other such log |
| drum sensor's range | in three logs, a rail at 99.5 % of the steady drum peak, undeclared |
| soil, drive, sensors | k1 1e7-6e7 (log-uniform), zeta 0.08-0.3, speed 1.6-2.2 times the resonance (at most 330 rad/s), redrawn where the linear model throws the drum off the soil, the passes of a log in rising k1; +-2 % along the pass, 3-8 s ramps, unilateral contact, noise 0.05-0.5 m/s^2, pickup lag 20-60 ms |

The soil and speed are redrawn where the linear model's steady soil force
exceeds the static drum load below the operating speed: such passes come out
``loss_of_contact``, never ``ok``, and cost the most to analyze; the light
roller keeps few soils it stays on (its ``k1`` reaches about 3e7 N/m here).
The contact stays unilateral in the simulator, so a pass near the limit may
still lift. ``k1`` through the contact loss has its own held-out batch
(``test_k1_contact_held_out``).

Goal: over the ``ok`` passes with a ``k1`` at least 93 % of the 95 %
intervals cover the truth (either crossing's stiffness or the steady mean)
and none is off by more than twice its half-width. Printed (``pytest -s``):
statuses and run time, coverage overall and per machine (and per band of
departure), median absolute log error and half-width, passes beyond twice
their half-width, the range of k1 per machine.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest

from . import independent as ind
from .honesty_batch import (
    LogPlan,
    PassPlan,
    analyze_logs,
    cache_folder,
    covered,
    machine_file,
    write_logs,
)
from .test_k1_beyond_priors import BANDS, _departures

pytestmark = pytest.mark.slow

#: Drawn after the thresholds were set: seeds no earlier batch in tests/physics used.
SEED = 8803
LOG_SEED = 8900
N_LOGS = 42
PASSES_PER_LOG = 6
KINDS = ("paper", "heavy", "light", "paper_low")
#: the highest operating speed drawn (rad/s, 52 Hz)
OMEGA_MAX = 330.0
MIN_OK = 200
#: draws of a pass's soil and speed before one keeps the drum on the soil
MAX_DRAWS = 200
MIN_COVERAGE = 0.93


def _stays_on_soil(r: ind.TrueRoller, k1: float, zeta: float, w_op: float) -> bool:
    """Whether the linear model keeps the drum on the soil: its steady soil
    force below the static drum load at every speed up to ``w_op`` (the
    written-out 3-DOF system, viscous soil). Lift-off passes come out
    ``loss_of_contact`` and never ``ok`` (the contact batch is
    ``test_k1_contact_held_out``); the simulator's contact stays unilateral."""
    c1 = 2.0 * zeta * math.sqrt(k1 * r.m1)
    M = np.array([[r.m1, 0, 0], [0, r.m2, r.m23], [0, r.m23, r.m3]])

    def mat(s1, s2, s3):
        return np.array([[s1 + s2, -s2, r.a * s2], [-s2, s2 + s3, -r.a * s2 + r.b * s3],
                         [r.a * s2, -r.a * s2 + r.b * s3, r.a**2 * s2 + r.b**2 * s3]])

    K, C = mat(k1, r.k2, r.k3), mat(c1, r.c2, r.c3)
    w = np.linspace(20.0, w_op, 300)
    A = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None]
    f = np.zeros((w.size, 3), complex)
    f[:, 0] = r.m0r * w**2
    x1 = np.linalg.solve(A, f[..., None])[:, 0, 0]
    return bool(np.max(np.abs((k1 + 1j * w * c1) * x1)) < r.static_drum_load_n)


def _passes(rng, roller: ind.TrueRoller, setting_ratio: float, setting: float, pulses: bool,
            m1_high: bool) -> tuple:
    """Passes whose soil (k1 1e7-6e7 log-uniform, zeta 0.08-0.3) and speed
    (1.6-2.2 times the resonance, at most ``OMEGA_MAX``) keep the drum on the
    soil (:func:`_stays_on_soil`, redrawn until they do), in rising ``k1``."""
    draws = []
    for _ in range(PASSES_PER_LOG):
        m1_added = float(rng.uniform(0.0, 0.10)) if m1_high else 0.0
        r = dataclasses.replace(roller, m0r=roller.m0r * setting_ratio,
                                m1=roller.m1 * (1.0 + m1_added))
        for _ in range(MAX_DRAWS):
            k = float(np.exp(rng.uniform(np.log(1e7), np.log(6e7))))
            zeta = float(rng.uniform(0.08, 0.3))
            w_op = min(float(rng.uniform(1.6, 2.2)) * r.omega_n3(k), OMEGA_MAX)
            if _stays_on_soil(r, k, zeta, w_op):
                break
        draws.append((k, zeta, w_op, m1_added))
    passes = []
    for j, (k, zeta, w_op, m1_added) in enumerate(sorted(draws)):
        steady_only = pulses and j == 2
        passes.append(PassPlan(
            k, zeta, w_op, float(rng.uniform(3.0, 8.0)), float(rng.uniform(3.0, 8.0)),
            t_steady=5.0, gradient=float(rng.uniform(-0.02, 0.02)), steady_only=steady_only,
            m0r_kgm=setting, m1_added=m1_added))
    return tuple(passes)


def _settings(kind: str, i: int) -> tuple[tuple, float]:
    """The declared settings and the one the log's passes run at (NaN: the
    file's): the paper's and the light roller at their low setting, half the
    heavy ones too (stiff soil at a high setting throws the drum off it)."""
    if kind == "paper":
        return (2.0, 1.0), 1.0
    if kind == "light":
        return (0.8, 0.4), 0.4
    if kind == "heavy" and (i // len(KINDS)) % 2 == 1:
        return (4.5, 2.25), 2.25
    return (), math.nan


def held_out_plans(n_logs: int = N_LOGS, seed: int = SEED) -> tuple[list[LogPlan], dict]:
    """The logs, and per log name its largest machine departure (default sigmas)."""
    rng = np.random.default_rng(seed)
    plans, z_max = [], {}
    for i in range(n_logs):
        kind = KINDS[i % len(KINDS)]
        name = f"held{i:02d}"
        fac, z_max[name] = _departures(rng, BANDS[(i // len(KINDS)) % 3])
        settings, setting = _settings(kind, i)
        pulses, m1_high = bool((i // 2) % 2), bool(rng.uniform() < 0.5)
        drum_gain, frame_gain = fac.pop("drum_gain"), fac.pop("frame_gain")
        m = machine_file(kind)
        ratio = setting / (settings[0] if settings else m.m0r_kgm) if settings else 1.0
        passes = _passes(rng, ind.TrueRoller.of(m, **fac), ratio, setting, pulses, m1_high)
        plans.append(LogPlan(
            name, kind, fac, drum_gain, frame_gain, passes,
            drum_noise=float(rng.uniform(0.05, 0.5)), lag_s=float(rng.uniform(0.02, 0.06)),
            markers=True, seed=LOG_SEED + i,
            pulse_jitter_s=10e-6 if pulses else math.nan,
            pulse_delay_s=float(rng.uniform(0.0, 1e-3)) if pulses else 0.0,
            m0r_settings_kgm=settings, amplitude_logged=bool(settings) and (i // 4) % 2 == 0,
            drum_rail_of_steady_peak=0.995 if i % 12 == 7 else math.nan))
    return plans, z_max


def outcome(lp: LogPlan, row: dict, tr: dict, z: float) -> dict:
    """One pass against its truth."""
    cov, err = covered(row, tr)
    half = 0.5 * math.log(row["k1_high_n_per_m"] / row["k1_low_n_per_m"]) \
        if np.isfinite(row["k1_n_per_m"]) else math.nan
    return dict(log=lp.name, machine=lp.machine, status=row["status"], covered=cov, err=err,
                half=half, z=z, m1_added=tr["plan"]["m1_added"],
                delay_s=lp.pulse_delay_s if np.isfinite(lp.pulse_jitter_s) else math.nan,
                clipped=bool(np.isfinite(lp.drum_rail_of_steady_peak)),
                message=row["message"], evidence=row.get("k1_evidence", ""), row=row, truth=tr)


def held_out_outcomes(folder, n_logs: int = N_LOGS, workers: int = 1) -> list[dict]:
    """Every pass of the held-out batch against its truth (logs cached in ``folder``)."""
    plans, z_max = held_out_plans(n_logs)
    logs = write_logs(folder, plans)
    rows = analyze_logs([p for p, _ in logs], workers=workers)
    out = []
    for lp, (_, truth), file_rows in zip(plans, logs, rows, strict=True):
        assert len(file_rows) == len(truth), (lp.name, len(file_rows), len(truth))
        out += [outcome(lp, row, tr, z_max[lp.name])
                for row, tr in zip(file_rows, truth, strict=True)]
    return out


def ok_with_k1(out: list[dict]) -> list[dict]:
    return [o for o in out if o["status"] == "ok" and np.isfinite(o["err"])]


def beyond_twice(o: dict) -> bool:
    return abs(o["err"]) > 2.0 * o["half"]


def _line(label: str, sel: list[dict]) -> str:
    ok = ok_with_k1(sel)
    if not ok:
        return f"  {label:<12} {len(sel):>6} {0:>4}"
    cov = 100 * np.mean([o["covered"] for o in ok])
    med = 100 * np.median(np.abs([o["err"] for o in ok]))
    hw = 100 * np.median([o["half"] for o in ok])
    return (f"  {label:<12} {len(sel):>6} {len(ok):>4} {cov:>9.1f} {med:>11.2f} "
            f"{hw:>10.2f} {sum(beyond_twice(o) for o in ok):>8}")


def print_summary(out: list[dict], seconds: float) -> None:
    statuses = {s: sum(o["status"] == s for o in out) for s in sorted({o["status"] for o in out})}
    print(f"\nheld-out batch: {len(out)} passes in {seconds:.0f} s, statuses {statuses}")
    print(f"  {'':<12} {'passes':>6} {'ok':>4} {'covered %':>9} {'med |err| %':>11} "
          f"{'med half %':>10} {'> 2 hw':>8}")
    for kind in KINDS:
        print(_line(kind, [o for o in out if o["machine"] == kind]))
    for kind in KINDS:
        k = [o["truth"]["k1_steady"] for o in ok_with_k1(out) if o["machine"] == kind]
        if k:
            print(f"    {kind}: ok k1 {min(k) / 1e6:.0f}-{max(k) / 1e6:.0f} MN/m")
    for lo, hi in BANDS:
        print(_line(f"z {lo:g}-{hi:g}", [o for o in out if lo < o["z"] <= hi
                                          or (lo < 1 and o["z"] <= hi)]))
    print(_line("m1 excess", [o for o in out if o["m1_added"] > 0]))
    print(_line("pulse late", [o for o in out if np.isfinite(o["delay_s"])]))
    print(_line("rail 99.5 %", [o for o in out if o["clipped"]]))
    print(_line("all", out))
    for o in ok_with_k1(out):
        if not o["covered"]:
            print(f"    {o['log']} ({o['machine']}) not covered: err {100 * o['err']:+.2f} %, "
                  f"half {100 * o['half']:.2f} %, z {o['z']:.2f}, m1 +{100 * o['m1_added']:.1f} "
                  f"%, delay {1e3 * o['delay_s']:.2f} ms, {o['evidence']}")


@pytest.fixture(scope="module")
def outcomes(request):
    t0 = time.perf_counter()
    out = held_out_outcomes(cache_folder(request, "k1-held-out"))
    print_summary(out, time.perf_counter() - t0)
    return out


def test_the_batch_is_what_it_claims(outcomes):
    assert len(outcomes) == N_LOGS * PASSES_PER_LOG
    ok = ok_with_k1(outcomes)
    assert len(ok) >= MIN_OK, len(ok)
    for kind in KINDS:
        assert sum(o["machine"] == kind for o in ok) >= 20, kind


def test_held_out_intervals_cover_the_truth(outcomes):
    """Goal: >= 93 % of the ``ok`` intervals cover the truth, none beyond twice its width."""
    ok = ok_with_k1(outcomes)
    cov = float(np.mean([o["covered"] for o in ok]))
    far = [(o["log"], round(o["err"], 4), round(o["half"], 4)) for o in ok if beyond_twice(o)]
    assert cov >= MIN_COVERAGE, cov
    assert not far, far

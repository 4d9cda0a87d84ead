"""k1 intervals when the machine departs from its file by more than the
tolerances the file declares: 48 passes from the independent simulator whose
machine errors reach twice the project's default tolerances, with the
departures no machine file names mixed in.

Departures, drawn per log (one machine, its sensors) and per pass:

| departure | range |
|---|---|
| masses, k2, k3, m0r, c2, c3, drum and frame gain | each uniform within +-z of its default 1-sigma (``pipeline.model.tolerances``; relative, or a log factor for damping), z drawn per log in the band 0.3-1, 1-1.5 or 1.5-2, one key at +-z |
| vibrating mass | in half the logs, 0-10 % above the true drum per pass (soil moving with it) |
| phase pulse | in half the logs, 10 us jitter and 0-1 ms late, undeclared; a pass marked inside its steady part |
| amplitude setting | the paper roller declares 2.0 and 1.0 kg m and runs at 1.0; three of the six heavy rollers declare 4.5 and 2.25 and run at 2.25; logged in every other log |
| drum sensor's range | in three logs, a rail at 99.5 % of the steady drum peak, undeclared: flat tops of a sample or two a cycle |
| drum sensor's mount | two more logs (8 passes) with the machine departures of the top band and a bracket resonating at 250 Hz (Q 10) between drum and sensor, undeclared (``sensor_chain``) |
| soil, drive, sensors | as the robustness batch: k1 1e7-4.5e7 rising along the log, zeta 0.08-0.3, +-2 % along the pass, 3-8 s ramps, unilateral contact, noise 0.05-0.5 m/s^2, pickup lag 20-60 ms |

The machine file is the nominal one with default tolerances. Printed (``pytest
-s``): coverage of the 95 % intervals over the passes with a ``k1``, overall
and per band of the largest machine departure in default sigmas, the ``ok``
passes and those beyond twice their half-width per band, and the same by
vibrating mass, pulse delay and setting.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.model.tolerances import LOG, default_tolerance, tolerance_kind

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
from .sensor_chain import write_chain_logs

pytestmark = pytest.mark.slow

N_LOGS = 12
PASSES_PER_LOG = 4
SEED = 4711  # the robustness batch draws from 2026
#: the largest machine departure per log, in default sigmas: three bands
BANDS = ((0.3, 1.0), (1.0, 1.5), (1.5, 2.0))
#: per block of three logs (one per band); the first heavy block at its low setting
KINDS = ("paper_low", "heavy", "paper", "heavy")
#: TrueRoller factor -> tolerance key; the gains are the sensors'
KEYS = (("m1", "m1_kg"), ("m2", "m2_kg"), ("m3", "m3_kgm2"), ("m23", "m23_kgm"),
        ("k2", "k2_n_per_m"), ("k3", "k3_n_per_m"), ("m0r", "m0r_kgm"),
        ("c2", "c2_ns_per_m"), ("c3", "c3_ns_per_m"), ("drum_gain", "drum_gain"),
        ("frame_gain", "frame_gain"))


def _factor(key: str, z: float) -> float:
    """The true value over the file's at ``z`` default sigmas of ``key``."""
    s = default_tolerance(key)
    return float(math.exp(z * s)) if tolerance_kind(key) == LOG else 1.0 + z * s


def _departures(rng, band: tuple[float, float]) -> tuple[dict, float]:
    """Factors of every key within +-z_max sigmas, one of them at +-z_max."""
    z_max = float(rng.uniform(*band))
    z = {short: float(rng.uniform(-z_max, z_max)) for short, _ in KEYS}
    edge = KEYS[int(rng.integers(len(KEYS)))][0]
    z[edge] = z_max * float(rng.choice([-1.0, 1.0]))
    return {short: _factor(key, z[short]) for short, key in KEYS}, z_max


def _settings(kind: str, i: int) -> tuple[tuple, float]:
    """The declared settings and the one the log's passes run at (NaN: the file's)."""
    if kind == "paper":
        return (2.0, 1.0), 1.0
    if kind == "heavy" and i // 3 == 1:
        return (4.5, 2.25), 2.25
    return (), math.nan


def _passes(rng, kind: str, setting: float, pulses: bool, m1_high: bool) -> tuple:
    roller = ind.TrueRoller.of(machine_file(kind))
    k = float(np.exp(rng.uniform(np.log(1e7), np.log(4.5e7))))
    w_op = float(rng.uniform(1.6, 2.2)) * roller.omega_n3(k)
    passes = []
    for j in range(PASSES_PER_LOG):
        steady_only = pulses and j == 2
        passes.append(PassPlan(
            k, float(rng.uniform(0.08, 0.3)), w_op, float(rng.uniform(3.0, 8.0)),
            float(rng.uniform(3.0, 8.0)), t_steady=10.0 if steady_only else 5.0,
            gradient=float(rng.uniform(-0.02, 0.02)), steady_only=steady_only,
            m0r_kgm=setting, m1_added=float(rng.uniform(0.0, 0.10)) if m1_high else 0.0))
        k *= 1.0 + float(rng.uniform(0.0, 0.12))
    return tuple(passes)


def beyond_plans(n_logs: int = N_LOGS, seed: int = SEED) -> tuple[list[LogPlan], dict]:
    """The logs, and per log name its largest machine departure (default sigmas)."""
    rng = np.random.default_rng(seed)
    plans, z_max = [], {}
    for i in range(n_logs):
        kind = KINDS[(i // 3) % len(KINDS)]
        fac, z_max[f"beyond{i:02d}"] = _departures(rng, BANDS[i % 3])
        settings, setting = _settings(kind, i)
        pulses, m1_high = bool(i % 2), bool(rng.uniform() < 0.5)
        passes = _passes(rng, kind, setting, pulses, m1_high)
        drum_gain, frame_gain = fac.pop("drum_gain"), fac.pop("frame_gain")
        plans.append(LogPlan(
            f"beyond{i:02d}", kind, fac, drum_gain, frame_gain, passes,
            drum_noise=float(rng.uniform(0.05, 0.5)), lag_s=float(rng.uniform(0.02, 0.06)),
            markers=pulses or i % 4 != 0, seed=300 + i,
            pulse_jitter_s=10e-6 if pulses else math.nan,
            pulse_delay_s=float(rng.uniform(0.0, 1e-3)) if pulses else 0.0,
            m0r_settings_kgm=settings, amplitude_logged=bool(settings) and i % 2 == 0,
            drum_rail_of_steady_peak=0.995 if i % 4 == 1 else math.nan))
    return plans, z_max


def mount_plans(seed: int = SEED + 1) -> tuple[list[LogPlan], dict]:
    """Two logs of the top band on an undeclared bracket (no pulse, no settings:
    the sensor chain's simulator takes the plain plans)."""
    rng = np.random.default_rng(seed)
    plans, z_max = [], {}
    for i, kind in enumerate(("paper_low", "heavy")):
        name = f"mount{i:02d}"
        fac, z_max[name] = _departures(rng, BANDS[-1])
        drum_gain, frame_gain = fac.pop("drum_gain"), fac.pop("frame_gain")
        plans.append(LogPlan(name, kind, fac, drum_gain, frame_gain,
                             _passes(rng, kind, math.nan, False, False),
                             drum_noise=float(rng.uniform(0.05, 0.5)),
                             lag_s=float(rng.uniform(0.02, 0.06)), seed=400 + i))
    return plans, z_max


@pytest.fixture(scope="module")
def outcomes(request):
    plans, z_max = beyond_plans()
    logs = write_logs(cache_folder(request, "honesty-beyond-priors"), plans)
    rows = analyze_logs([p for p, _ in logs], workers=1)
    out = []
    for lp, (_, truth), file_rows in zip(plans, logs, rows, strict=True):
        assert len(file_rows) == len(truth), (lp.name, len(file_rows), len(truth))
        for row, tr in zip(file_rows, truth, strict=True):
            out.append(_outcome(lp, row, tr, z_max[lp.name], "none"))
    out += _mount_outcomes(request)
    _print(out)
    return out


def _mount_outcomes(request) -> list[dict]:
    plans, z_max = mount_plans()
    logs = write_chain_logs(cache_folder(request, "honesty-beyond-mount"), plans,
                            bracket=(250.0, 10.0))
    rows = analyze_logs([logs[lp.name]["plain"] for lp in plans], workers=1)
    out = []
    for lp, file_rows in zip(plans, rows, strict=True):
        truth = logs[lp.name]["truth"]
        assert len(file_rows) == len(truth), (lp.name, len(file_rows), len(truth))
        for row, tr in zip(file_rows, truth, strict=True):
            out.append(_outcome(lp, row, tr, z_max[lp.name], "250 Hz bracket"))
    return out


def _outcome(lp: LogPlan, row: dict, tr: dict, z: float, mount: str) -> dict:
    cov, err = covered(row, tr)
    half = 0.5 * math.log(row["k1_high_n_per_m"] / row["k1_low_n_per_m"]) \
        if np.isfinite(row["k1_n_per_m"]) else math.nan
    return dict(log=lp.name, status=row["status"], covered=cov, err=err, half=half, z=z,
                m1_added=tr["plan"].get("m1_added", 0.0),
                delay_s=lp.pulse_delay_s if np.isfinite(lp.pulse_jitter_s) else math.nan,
                evidence=row["k1_evidence"], setting=_setting_label(lp),
                message=row["message"], mount=mount,
                clipped=bool(np.isfinite(lp.drum_rail_of_steady_peak)))


def _setting_label(lp: LogPlan) -> str:
    if not lp.m0r_settings_kgm:
        return "the file's m0r"
    return "low, logged" if lp.amplitude_logged else "low, inferred"


def _table_row(label: str, sel: list[dict]) -> str:
    with_k1 = [o for o in sel if np.isfinite(o["err"])]
    ok = [o for o in sel if o["status"] == "ok"]
    far = [o for o in ok if abs(o["err"]) > 2.0 * o["half"]]
    cov = 100 * np.mean([o["covered"] for o in with_k1]) if with_k1 else math.nan
    ok_cov = sum(o["covered"] for o in ok)
    med = 100 * np.median(np.abs([o["err"] for o in ok])) if ok else math.nan
    return (f"  {label:<16} {len(sel):>6} {len(with_k1):>7} {cov:>9.1f} {len(ok):>4} "
            f"{ok_cov:>10} {len(far):>9} {med:>11.2f}")


def _print(out: list[dict]) -> None:
    statuses = {s: sum(o["status"] == s for o in out) for s in sorted({o["status"] for o in out})}
    print(f"\nbeyond the priors: {len(out)} passes, statuses {statuses}")
    head = (f"  {'':<16} {'passes':>6} {'with k1':>7} {'covered %':>9} {'ok':>4} "
            f"{'ok covered':>10} {'ok > 2 hw':>9} {'ok med err %':>11}")
    groups = {
        "largest machine departure (default sigmas)": [
            (f"<= {hi:g}" if lo < 1 else f"{lo:g}-{hi:g}",
             lambda o, lo=lo, hi=hi: (o["z"] <= hi) and (o["z"] > lo or lo < 1))
            for lo, hi in BANDS],
        "vibrating mass above the drum": [
            ("none", lambda o: o["m1_added"] == 0.0),
            ("0-5 %", lambda o: 0.0 < o["m1_added"] <= 0.05),
            ("5-10 %", lambda o: o["m1_added"] > 0.05)],
        "undeclared pulse delay": [
            ("no pulse", lambda o: not np.isfinite(o["delay_s"])),
            ("0-0.5 ms", lambda o: o["delay_s"] <= 0.5e-3),
            ("0.5-1 ms", lambda o: o["delay_s"] > 0.5e-3)],
        "amplitude setting": [(s, lambda o, s=s: o["setting"] == s)
                              for s in ("the file's m0r", "low, logged", "low, inferred")],
        "drum sensor": [("as it should", lambda o: o["mount"] == "none" and not o["clipped"]),
                        ("rail in steady", lambda o: o["clipped"]),
                        ("250 Hz bracket", lambda o: o["mount"] != "none")],
    }
    for title, bands in groups.items():
        print(f"  by {title}:\n{head}")
        for label, pick in bands:
            print(_table_row(label, [o for o in out if pick(o)]))
    print(head)
    print(_table_row("all", out))
    for o in out:
        if o["status"] == "ok" and not o["covered"]:
            print(f"    {o['log']} not covered: err {100 * o['err']:+.2f} %, half "
                  f"{100 * o['half']:.2f} %, z {o['z']:.2f}, m1 +{100 * o['m1_added']:.1f} %, "
                  f"delay {1e3 * o['delay_s']:.2f} ms, {o['setting']}, {o['evidence']}")


def test_intervals_cover_beyond_the_priors(outcomes):
    """Goal: 90 % of the intervals cover the truth over the passes with a ``k1``."""
    with_k1 = [o for o in outcomes if np.isfinite(o["err"])]
    assert len(outcomes) == (N_LOGS + len(mount_plans()[0])) * PASSES_PER_LOG
    assert with_k1, "no pass gave a k1"
    assert np.mean([o["covered"] for o in with_k1]) >= 0.90

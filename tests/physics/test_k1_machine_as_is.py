"""``k1`` on the machine as it is, not as its file says, against the
independent simulator (equations written out, RK4, unilateral contact), read
back through the whole chain from MCAP:

- amplitude settings: a roller declaring settings of 2.0 and 1.0 kg m
  (``m0r_kgm`` 2.0) with passes at the low one, the setting logged
  (``/vibrator/amplitude``) or left for the analysis to find;
- a setting changed inside a pass's steady part (0.3 s raised cosine): the
  run-up at one setting, the run-down at the other;
- more mass vibrating with the drum than the file's ``m1`` (+5 %, soil
  moving with it), soft to stiff soil, two machines;
- the phase pulse 0.4 and 1.0 ms later than the file says (it declares no
  delay), in files whose other passes sweep, with a pass marked inside its
  steady part (pulse evidence only).

Figures printed (``pytest -s``): per pass its status, ``k1`` against the
truth with the interval, the setting the analysis reports, and the track's
coverage and error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from . import independent as ind
from .honesty_batch import LogPlan, PassPlan, analyzed_passes, cache_folder, machine_file

pytestmark = pytest.mark.slow

SETTINGS_KGM = (2.0, 1.0)
LOW, HIGH = 1.0, 2.0
#: the switched pass: steady from 4 to 12 s after the run-up's start
SWITCH_T_S = 7.5


def _low(k1, zeta=0.2):
    return PassPlan(k1, zeta, 264.0, 4.0, 4.0, t_steady=5.0, m0r_kgm=LOW)


def _settings_log(name, logged, seed, first, then):
    """Passes at the low setting, a control at the high one, and one switched
    from ``first`` to ``then`` mid-steady. The high setting's passes run on
    soft soil (1.2e7 N/m, zeta 0.25): there the drum stays on the soil
    through the resonance at 2.0 kg m, so they stand for the setting, not for
    the contact loss."""
    passes = (_low(2e7), PassPlan(1.2e7, 0.25, 264.0, 4.0, 4.0, t_steady=5.0, m0r_kgm=HIGH),
              _low(3e7),
              PassPlan(1.2e7, 0.25, 264.0, 4.0, 4.0, t_steady=8.0, m0r_kgm=first,
                       switch_to_kgm=then, switch_t_s=SWITCH_T_S))
    return LogPlan(name, "paper", {"k2": 1.1, "m2": 1.02, "c2": 1.4}, 1.02, 0.99, passes,
                   seed=seed, m0r_settings_kgm=SETTINGS_KGM, amplitude_logged=logged)


def _heavy_omega():
    # twice the heavy roller's resonance on 2.5e7 N/m (the simulator's own model)
    return 2.0 * ind.TrueRoller.of(machine_file("heavy")).omega_n3(2.5e7)


def _m1_logs():
    plus = 0.05
    paper = tuple(PassPlan(k, z, 264.0, 4.0, 4.0, t_steady=5.0, m1_added=plus)
                  for k, z in ((1e7, 0.2), (2e7, 0.2), (3e7, 0.22), (4e7, 0.25)))
    w = _heavy_omega()
    heavy = tuple(PassPlan(k, 0.2, w, 4.0, 4.0, t_steady=5.0, m1_added=plus)
                  for k in (1.2e7, 2.5e7, 4e7))
    return [LogPlan("m1-plus5-paper", "paper_low", {}, 1.0, 1.0, paper, seed=93),
            LogPlan("m1-plus5-heavy", "heavy", {"k2": 0.95}, 1.01, 1.0, heavy, seed=94)]


def _latency_log(name, delay_s, seed):
    passes = (PassPlan(2e7, 0.2, 264.0, 4.0, 4.0, t_steady=10.0),
              PassPlan(3e7, 0.2, 264.0, 4.0, 4.0, t_steady=14.0, steady_only=True),
              PassPlan(3.5e7, 0.22, 264.0, 4.0, 4.0, t_steady=10.0))
    return LogPlan(name, "paper_low", {}, 1.0, 1.0, passes, seed=seed, pulse_jitter_s=10e-6,
                   pulse_delay_s=delay_s)


PLANS = [
    _settings_log("amp-logged", True, 91, HIGH, LOW),
    _settings_log("amp-inferred", False, 92, LOW, HIGH),
    *_m1_logs(),
    _latency_log("latency-0.4ms", 0.4e-3, 95),
    _latency_log("latency-1.0ms", 1.0e-3, 96),
]


@pytest.fixture(scope="module")
def logs(request):
    return analyzed_passes(cache_folder(request, "k1-machine-as-is"), PLANS)


def _k1(row, prefix="k1"):
    return tuple(float(row.get(f"{prefix}{c}", math.nan))
                 for c in ("_n_per_m", "_low_n_per_m", "_high_n_per_m"))


def _line(result, truth, true_k1):
    k, lo, hi = _k1(result.row)
    err = math.log(k / true_k1) if np.isfinite(k) else math.nan
    return (f"pass {result.pass_no} {result.status}: k1 {k:.4g} [{lo:.4g}, {hi:.4g}] against "
            f"{true_k1:.4g} ({100 * err:+.2f} %), setting {truth['m0r_kgm']:g} kg m, reported "
            f"{result.row.get('m0r_kgm', 'none')} ({result.row.get('m0r_evidence', 'none')}), "
            f"air sweep/steady {100 * truth['lifted_sweep']:.1f}/"
            f"{100 * truth['lifted_steady']:.1f} %: {result.message[:70]}")


def _track(result, truth):
    """Per valued point: time, error in log k1, 95 % half-width, covered."""
    tr = result.track
    if tr is None:
        return np.array([]), np.array([]), np.array([]), np.array([], bool)
    true = np.interp(tr.t_s, truth["track_t_s"], truth["track_k1"])
    have = np.isfinite(tr.k1_n_per_m)
    err = np.log(tr.k1_n_per_m[have] / true[have])
    half = 0.5 * np.log(tr.k1_high_n_per_m[have] / tr.k1_low_n_per_m[have])
    cover = (tr.k1_low_n_per_m[have] <= true[have]) & (true[have] <= tr.k1_high_n_per_m[have])
    return tr.t_s[have], err, half, cover


@pytest.mark.parametrize("log", ["amp-logged", "amp-inferred"])
def test_passes_at_the_low_setting(logs, log):
    """Goal: ``ok``, within 2 %, covered, the pass's setting reported."""
    low = [(r, t) for r, t in logs[log] if t["m0r_kgm"] == LOW
           and not np.isfinite(t["plan"]["switch_to_kgm"])]
    control = [(r, t) for r, t in logs[log] if t["m0r_kgm"] == HIGH
               and not np.isfinite(t["plan"]["switch_to_kgm"])]
    print(f"\n{log}: machine file m0r_kgm {HIGH}, settings {SETTINGS_KGM}")
    for r, t in low + control:
        print("  " + _line(r, t, t["k1_steady"]))
    assert len(low) == 2
    for r, t in low:
        k, lo, hi = _k1(r.row)
        assert r.status == "ok", (r.pass_no, r.message)
        assert abs(math.log(k / t["k1_steady"])) <= 0.02
        assert lo <= t["k1_steady"] <= hi
        assert r.row.get("m0r_kgm") == pytest.approx(LOW)


@pytest.mark.parametrize("log", ["amp-logged", "amp-inferred"])
def test_a_pass_switched_mid_steady(logs, log):
    """Goal: each end fitted at its own setting and covered; the track split
    at the change (valued points on both sides, none inside the transition);
    no track point beyond twice its interval's half-width."""
    r, t = next((r, t) for r, t in logs[log] if np.isfinite(t["plan"]["switch_to_kgm"]))
    ends = {"up": (_k1(r.row, "k1_up"), t["k1_up"]), "down": (_k1(r.row, "k1_down"), t["k1_down"])}
    print(f"\n{log}: pass {r.pass_no} switched {t['m0r_kgm']:g} -> {t['m0r_end_kgm']:g} kg m "
          f"at {t['switch_t_s']:.2f} s: {r.status}: {r.message[:80]}")
    for end, ((k, lo, hi), true) in ends.items():
        print(f"  run-{end}: k1 {k:.4g} [{lo:.4g}, {hi:.4g}] against {true:.4g}"
              + (f" ({100 * math.log(k / true):+.2f} %)" if np.isfinite(k) else ""))
    ts, err, half, cover = _track(r, t)
    t0, t1 = t["switch_t_s"], t["switch_t_s"] + t["plan"]["switch_s"]
    far = np.abs(err) > 2.0 * half
    print(f"  track: {ts.size} points, {int(np.sum(ts < t0))} before the change, "
          f"{int(np.sum(ts > t1))} after, {int(np.sum((ts >= t0) & (ts <= t1)))} inside; "
          f"coverage {100 * cover.mean() if cover.size else math.nan:.1f} %, beyond twice the "
          f"half-width {int(far.sum())}, worst |error| "
          f"{100 * np.abs(err).max() if err.size else math.nan:.1f} %")
    for end, ((_, lo, hi), true) in ends.items():
        assert lo <= true <= hi, f"run-{end} not covered"
    assert np.sum(ts < t0) > 0 and np.sum(ts > t1) > 0
    assert not np.any((ts >= t0) & (ts <= t1))
    assert not far.any()


def test_more_mass_vibrating_than_the_file_says(logs):
    """Goal: every ``ok`` pass covered (and at least half the passes ``ok``:
    a heavier drum is still the 3-DOF model, so a fit that gives up on them
    has not met it); the track's coverage reported."""
    passes = logs["m1-plus5-paper"] + logs["m1-plus5-heavy"]
    print("\nvibrating mass 5 % above the file's m1:")
    points = covered_points = 0
    for r, t in passes:
        _, _, _, cover = _track(r, t)
        points, covered_points = points + cover.size, covered_points + int(cover.sum())
        print(f"  {r.source} " + _line(r, t, t["k1_steady"])
              + f"; track {int(cover.sum())}/{cover.size} covered")
    print(f"  track coverage over the passes: {covered_points}/{points} "
          f"({100 * covered_points / max(points, 1):.1f} %)")
    ok = [(r, t) for r, t in passes if r.status == "ok"]
    assert len(ok) >= len(passes) / 2
    for r, t in ok:
        _, lo, hi = _k1(r.row)
        assert lo <= t["k1_steady"] <= hi, (r.source, r.pass_no)


@pytest.mark.parametrize("log", ["latency-0.4ms", "latency-1.0ms"])
def test_undeclared_pulse_latency(logs, log):
    """Goal: the steady-only pass ``ok`` on the pulse and covered, every
    pulse-evidence ``ok`` covered; each pass's track within 2 % (median)."""
    print(f"\n{log} (not declared):")
    medians = []
    for r, t in logs[log]:
        _, err, _, cover = _track(r, t)
        medians.append(float(np.median(np.abs(err))) if err.size else math.inf)
        print(f"  {_line(r, t, t['k1_steady'])}; evidence {r.row['k1_evidence'] or 'none'}, "
              f"track median |error| {100 * medians[-1]:.2f} %, coverage "
              f"{100 * cover.mean() if cover.size else math.nan:.1f} % of {cover.size}")
    r, t = next((r, t) for r, t in logs[log] if t["plan"]["steady_only"])
    assert r.status == "ok" and r.row["k1_evidence"] == "pulse", r.message
    for r, t in logs[log]:
        if r.status == "ok" and r.row["k1_evidence"] == "pulse":
            _, lo, hi = _k1(r.row)
            assert lo <= t["k1_steady"] <= hi, r.pass_no
    assert max(medians) <= 0.02

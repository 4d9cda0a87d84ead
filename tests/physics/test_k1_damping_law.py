"""``k1`` on a soil whose damping is not a fixed viscous dashpot, against the
independent simulator (equations written out, RK4, shares no code with the
fit), read back through the whole chain from MCAP:

- a frequency-independent loss factor, ``c1 = eta k1 / omega(t)`` (eta 0.2 to
  0.4), with the eccentric's phase pulse (10 us jitter) and without it;
- a damping ratio held as the stiffness varies along the lane (``c1 = 2 zeta
  sqrt(k1(t) m1)``) through soil twice as stiff, and half as stiff, as the
  sweeps' soil;
- held out, drawn after the law's threshold was set on the logs above: three
  machines, loss factors and viscous soils, pulses late by 0-1 ms.

Figures printed (``pytest -s``): per pass its status, ``k1`` error and
coverage, the damping law found, and its track's median error and coverage
point by point.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from . import independent as ind
from .honesty_batch import LogPlan, PassPlan, analyzed_passes, cache_folder, covered, machine_file

pytestmark = pytest.mark.slow

OMEGA = 264.0
#: the soft or stiff stretch inside the steady part (s from the run-up's start)
BOX = (("box_t0_s", 7.0), ("box_t1_s", 14.0), ("box_edge_s", 0.3))


def _eta(k1, eta, steady_only=False):
    return PassPlan(k1, 0.2, OMEGA, 4.0, 4.0, t_steady=14.0, steady_only=steady_only,
                    unilateral=False, soil_extra=(("loss_factor", eta),))


def _zeta(k1, zeta, factor):
    return PassPlan(k1, zeta, OMEGA, 4.0, 4.0, t_steady=14.0, unilateral=False,
                    soil_extra=(("zeta_follows_k1", True), ("box_depth", 1.0 - factor)) + BOX)


PLANS = [
    LogPlan("eta-pulse", "paper_low", {}, 1.0, 1.0, (
        _eta(2e7, 0.4), _eta(3e7, 0.4, steady_only=True), _eta(4e7, 0.2)),
        seed=91, pulse_jitter_s=10e-6),
    LogPlan("eta-amplitude", "paper_low", {}, 1.0, 1.0, (
        _eta(2e7, 0.4), _eta(3e7, 0.3), _eta(4e7, 0.2)), seed=92),
    LogPlan("zeta-x2", "paper_low", {}, 1.0, 1.0, (
        _zeta(2e7, 0.3, 2.0), _zeta(4e7, 0.3, 0.5), _zeta(2e7, 0.15, 2.0)), seed=93),
]


def held_out_plans(seed: int = 5203) -> list[LogPlan]:
    """Drawn after the law's threshold was set on :data:`PLANS`: the paper's,
    a heavy and a light roller; soils with a loss factor 0.15-0.45 or viscous
    (zeta 0.08-0.3); half the logs with the pulse, late by 0-1 ms, undeclared."""
    rng = np.random.default_rng(seed)
    plans = []
    for i, kind in enumerate(("paper_low", "heavy", "light", "paper_low", "heavy", "light")):
        roller = ind.TrueRoller.of(machine_file(kind))
        lossy, pulse = i < 3, bool(i % 2 == 0)
        passes = []
        for j in range(3):
            k = float(np.exp(rng.uniform(np.log(1.2e7), np.log(5e7))))
            w_op = min(float(rng.uniform(1.6, 2.2)) * roller.omega_n3(k), 330.0)
            extra = (("loss_factor", float(rng.uniform(0.15, 0.45))),) if lossy else ()
            passes.append(PassPlan(k, float(rng.uniform(0.08, 0.3)), w_op,
                                   float(rng.uniform(3.0, 6.0)), float(rng.uniform(3.0, 6.0)),
                                   t_steady=8.0, unilateral=False, soil_extra=extra,
                                   steady_only=pulse and j == 1))
        plans.append(LogPlan(f"law{i:02d}-{kind}-{'eta' if lossy else 'viscous'}", kind, {},
                             1.0, 1.0, tuple(passes), drum_noise=float(rng.uniform(0.05, 0.4)),
                             seed=600 + i, pulse_jitter_s=10e-6 if pulse else math.nan,
                             pulse_delay_s=float(rng.uniform(0.0, 1e-3)) if pulse else 0.0))
    return plans


@pytest.fixture(scope="module")
def logs(request):
    return analyzed_passes(cache_folder(request, "k1-damping-law"), PLANS)


@pytest.fixture(scope="module")
def held_out(request):
    return analyzed_passes(cache_folder(request, "k1-damping-law-held-out"), held_out_plans())


def _track(result, truth):
    """The track's log errors and coverage at its points with a value."""
    tr = result.track
    assert tr is not None, (result.pass_no, result.status)
    true = np.interp(tr.t_s, truth["track_t_s"], truth["track_k1"])
    have = np.isfinite(tr.k1_n_per_m)
    err = np.log(tr.k1_n_per_m[have] / true[have])
    cover = (tr.k1_low_n_per_m[have] <= true[have]) & (true[have] <= tr.k1_high_n_per_m[have])
    return tr, have, err, cover


def _c1_truth(truth) -> float:
    """The soil's ``c1`` at the operating speed on its base stiffness (N s/m)."""
    plan = truth["plan"]
    extra = dict(plan["soil_extra"])
    if extra.get("loss_factor"):
        return extra["loss_factor"] * plan["k1"] / plan["omega_op"]
    return 2.0 * plan["zeta"] * np.sqrt(plan["k1"] * truth["m1_kg"])


def _report(log, result, truth):
    row = result.row
    tr, have, err, cover = _track(result, truth)
    ok, e = covered(row, truth)
    c1 = float(row.get("c1_ns_per_m", np.nan))
    k_loss = float(row.get("k1_loss_factor_n_per_m", np.nan))
    print(f"\n{log} pass {result.pass_no} ({result.status}, {row.get('k1_evidence')}, "
          f"loss-factor end {100 * (k_loss / truth['k1_steady'] - 1):+.1f} %): "
          f"k1 {100 * e:+.2f} % covered {ok}, c1 "
          f"{100 * (c1 / _c1_truth(truth) - 1):+.1f} %; track median |error| "
          f"{100 * np.median(np.abs(err)):.2f} %, coverage {cover.sum()}/{cover.size}, "
          f"median half-width "
          f"{100 * np.median(np.log(tr.k1_high_n_per_m[have] / tr.k1_n_per_m[have])):.1f} %")
    return ok, err, cover


def test_every_ok_pass_covers_its_truth(logs):
    missed = []
    for log, passes in logs.items():
        for result, truth in passes:
            ok, _, _ = _report(log, result, truth)
            if result.status == "ok" and not ok:
                missed.append((log, result.pass_no))
    assert not missed


def test_pulse_track_under_a_loss_factor(logs):
    """Over the pulse tracks' points: median |error| <= 1 %, coverage >= 90 %;
    and no pass's track beyond 1.5 % or below 90 %."""
    figures, errors, covers = [], [], []
    for result, truth in logs["eta-pulse"]:
        assert result.track.evidence == "pulse"
        _, _, err, cover = _track(result, truth)
        errors.append(np.abs(err))
        covers.append(cover)
        figures.append((result.pass_no, float(np.median(np.abs(err))), float(cover.mean())))
    errors, covers = np.concatenate(errors), np.concatenate(covers)
    print("\neta-pulse: pass, median |error|, coverage: " + ", ".join(
        f"{n} {100 * e:.2f} % {100 * c:.0f} %" for n, e, c in figures)
        + f"; all points: {100 * np.median(errors):.2f} %, {100 * covers.mean():.1f} %")
    assert np.median(errors) <= 0.01 and covers.mean() >= 0.9
    assert all(e <= 0.015 and c >= 0.9 for _, e, c in figures)


def test_the_latency_floor_keeps_the_pulse_on_time(logs):
    """The pulses are on time; read against a dashpot the phase says 0.3 ms
    early. The delay taken off is the one a loss factor and a latency >= 0
    allow together: within 0.15 ms of the truth."""
    for result, _ in logs["eta-pulse"]:
        b = result.track_basis
        assert b is not None and abs(b.pulse_delay_s) < 1.5e-4, b.pulse_delay_s


def test_amplitude_track_under_a_loss_factor(logs):
    cover = [_track(result, truth)[3].mean() for result, truth in logs["eta-amplitude"]]
    assert min(cover) >= 0.9


def test_track_through_soil_twice_as_stiff_at_constant_zeta(logs):
    """Coverage >= 90 % of all points at zeta 0.3 (and 0.15)."""
    n = hit = 0
    for result, truth in logs["zeta-x2"]:
        _, _, err, cover = _track(result, truth)
        n, hit = n + cover.size, hit + int(cover.sum())
    print(f"\nzeta-x2: {hit}/{n} points covered")
    assert hit >= 0.9 * n


def test_held_out_laws_and_delays(held_out):
    """On the held-out logs every ``ok`` pass covers its truth, no viscous
    soil is read as a loss factor (nor the reverse), and the tracks' points
    are covered in >= 90 %."""
    missed, wrong, n, hit = [], [], 0, 0
    for log, passes in held_out.items():
        for result, truth in passes:
            ok, e = covered(result.row, truth)
            law = result.row.get("damping_law", "")
            print(f"\n{log} pass {result.pass_no} ({result.status}, "
                  f"{result.row.get('k1_evidence')}, law {law or '-'}): k1 {100 * e:+.2f} % "
                  f"covered {ok}")
            if result.status == "ok" and not ok:
                missed.append((log, result.pass_no))
            if law == ("viscous" if "eta" in log else "loss_factor"):
                wrong.append((log, result.pass_no, law))
            if result.track is not None:
                _, _, _, cover = _track(result, truth)
                n, hit = n + cover.size, hit + int(cover.sum())
    print(f"\nheld out: {hit}/{n} track points covered")
    assert not missed and not wrong
    assert hit >= 0.9 * n

"""The stiffness track against the soil's truth along the pass, on logs from the
independent simulator (equations written out, RK4, unilateral contact), read
back through the whole chain: gradients, a soft spot, a step, random fields.

Figures printed (``pytest -s``): the track's RMS error, the coverage of its
95 % intervals point by point, the step response (10-90 %) in metres of
travel, the soft spot's depth and place.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.fit import track as track_module

from .honesty_batch import LogPlan, PassPlan, analyzed_passes, cache_folder

pytestmark = pytest.mark.slow

V_4KMH = 4.0 / 3.6
#: steady 20 s after a 4 s run-up: the soil features sit in it
T_UP, T_STEADY, T_DOWN = 4.0, 20.0, 4.0
SPOT_M = 3.0


def _box(depth, t0, t1, edge=0.05):
    return (("box_depth", depth), ("box_t0_s", t0), ("box_t1_s", t1), ("box_edge_s", edge))


def _field(sd, corr_m, v, seed):
    return (("field_sd", sd), ("field_corr_s", corr_m / v), ("field_seed", seed))


def _plan(k1, extra=(), gradient=0.0, omega=264.0):
    return PassPlan(k1, 0.2, omega, T_UP, T_DOWN, t_steady=T_STEADY, gradient=gradient,
                    soil_extra=extra)


SPOT_T0 = T_UP + 8.0
PLANS = [
    LogPlan("track-paper", "paper_low", {}, 1.0, 1.0, (
        _plan(2.5e7, gradient=0.3),
        _plan(2.5e7, gradient=-0.3),
        _plan(2.5e7, _box(0.4, SPOT_T0, SPOT_T0 + SPOT_M / V_4KMH)),
        _plan(3e7, _box(0.25, SPOT_T0, 99.0)),  # a step: softer from here on
        _plan(2.5e7, _field(0.1, 3.0, 2.0 / 3.6, 11)),
        _plan(3e7, _field(0.1, 8.0, 6.0 / 3.6, 12)),
    ), seed=71),
    # the real machine and its sensors off the machine file
    LogPlan("track-off", "paper_low", {"k2": 1.15, "k3": 0.9, "m2": 1.04, "c2": 1.8, "c3": 0.6},
            1.03, 0.98, (
                _plan(2.5e7, gradient=0.3),
                _plan(2.5e7, _box(0.4, SPOT_T0, SPOT_T0 + SPOT_M / V_4KMH)),
                _plan(3e7, _field(0.1, 5.0, V_4KMH, 13)),
            ), seed=72),
]


@pytest.fixture(scope="module")
def tracks(request):
    return analyzed_passes(cache_folder(request, "k1-track"), PLANS)


def _against_truth(result, truth):
    tr = result.track
    assert tr is not None, f"pass {result.pass_no}: no track ({result.status})"
    truth_k1 = np.interp(tr.t_s, truth["track_t_s"], truth["track_k1"])
    have = np.isfinite(tr.k1_n_per_m)
    err = np.log(tr.k1_n_per_m[have] / truth_k1[have])
    cover = (tr.k1_low_n_per_m[have] <= truth_k1[have]) & (truth_k1[have]
                                                           <= tr.k1_high_n_per_m[have])
    return tr, truth_k1, have, err, cover


def test_gradient_track_rms(tracks):
    rms = []
    for log in ("track-paper", "track-off"):
        for result, truth in tracks[log]:
            if dict(truth["plan"])["gradient"]:
                _, _, have, err, cover = _against_truth(result, truth)
                rms.append(float(np.sqrt(np.mean(err**2))))
                print(f"\n{log} pass {result.pass_no} gradient {truth['plan']['gradient']:+.0%}: "
                      f"track RMS {100 * rms[-1]:.2f} %, coverage {100 * cover.mean():.1f} %, "
                      f"{have.sum()} points; pass {result.status}, heterogeneity "
                      f"{result.row['k1_track_heterogeneity']:.1f}")
                assert "varies" in result.row["warnings"]
    assert max(rms) <= 0.03


def _spot_figures(result, truth):
    tr, truth_k1, have, err, cover = _against_truth(result, truth)
    t_run_up = truth["t_start_s"]
    x = (tr.t_s - t_run_up - SPOT_T0) * V_4KMH  # metres from the spot's start
    inside = have & (x > 0.5) & (x < SPOT_M - 0.5)
    outside = have & ((x < -2.0) | (x > SPOT_M + 2.0))
    base = np.median(tr.k1_n_per_m[outside])
    depth = 1.0 - np.median(tr.k1_n_per_m[inside]) / base
    true_depth = 1.0 - np.median(truth_k1[inside]) / np.median(truth_k1[outside])
    # the spot's place: the centre of the stretch below half its depth
    low = have & (tr.k1_n_per_m < base * (1.0 - 0.5 * depth))
    centre = 0.5 * (x[low].min() + x[low].max()) if low.any() else math.nan
    return depth, true_depth, centre - 0.5 * SPOT_M, cover.mean()


def test_soft_spot_depth_and_place(tracks):
    for log in ("track-paper", "track-off"):
        result, truth = next((r, t) for r, t in tracks[log]
                             if dict(t["plan"]["soil_extra"]).get("box_t1_s", 0) < 50
                             and t["plan"]["soil_extra"])
        depth, true_depth, place_err, cov = _spot_figures(result, truth)
        print(f"\n{log}: 3 m soft spot: depth {100 * depth:.1f} % (truth "
              f"{100 * true_depth:.1f} %), place off by {place_err:+.2f} m, coverage "
              f"{100 * cov:.1f} %; pass k1 {result.row['k1_n_per_m']:.4g} ({result.status})")
        assert abs(depth - true_depth) <= 0.1 * true_depth
        assert abs(place_err) <= 1.0


def test_step_response_in_metres(tracks):
    result, truth = next((r, t) for r, t in tracks["track-paper"]
                         if dict(t["plan"]["soil_extra"]).get("box_t1_s", 0) > 50)
    tr, _, have, _, _ = _against_truth(result, truth)
    x = (tr.t_s - truth["t_start_s"] - SPOT_T0) * V_4KMH
    before = np.median(tr.k1_n_per_m[have & (x < -2.0)])
    after = np.median(tr.k1_n_per_m[have & (x > 2.0)])
    frac = (before - tr.k1_n_per_m) / (before - after)
    near = have & (np.abs(x) < 2.0)
    xs, fs = x[near], frac[near]
    x10 = float(np.interp(0.1, fs, xs)) if np.all(np.diff(fs) > -0.05) else xs[fs > 0.1][0]
    x90 = float(np.interp(0.9, fs, xs)) if np.all(np.diff(fs) > -0.05) else xs[fs > 0.9][0]
    print(f"\nstep of -25 % at 4 km/h: 10-90 % over {x90 - x10:.2f} m "
          f"(the track's resolution {tr.resolution_s:.2f} s = "
          f"{tr.resolution_s * V_4KMH:.2f} m), centred {0.5 * (x10 + x90):+.2f} m off")
    assert x90 - x10 <= 1.0
    assert abs(0.5 * (x10 + x90)) <= 0.5


def test_every_track_covers_its_truth(tracks):
    rows = []
    for log, passes in tracks.items():
        for result, truth in passes:
            _, _, have, err, cover = _against_truth(result, truth)
            rows.append((log, result.pass_no, cover.mean(), float(np.sqrt(np.mean(err**2))),
                         have.sum()))
    print("\nlog, pass: coverage, RMS, points")
    for log, n, c, r, k in rows:
        print(f"  {log} {n}: {100 * c:.1f} %, {100 * r:.2f} %, {k}")
    assert all(c >= 0.9 for _, _, c, _, _ in rows)


def test_a_wrong_drum_model_fails_the_bar(request, monkeypatch):
    """The gradient bar can fail: with the track's drum dynamic stiffness 1 % off
    (a deliberate error in the engine the fit shares), the same logs miss it."""
    true_d = track_module.drum_dynamic_stiffness
    monkeypatch.setattr(track_module, "drum_dynamic_stiffness",
                        lambda machine, omega: 1.01 * true_d(machine, omega))
    wrong = analyzed_passes(cache_folder(request, "k1-track"), PLANS)
    rms = [float(np.sqrt(np.mean(_against_truth(r, t)[3] ** 2)))
           for log in wrong.values() for r, t in log if t["plan"]["gradient"]]
    print(f"\nwith D 1 % off: gradient track RMS {', '.join(f'{100 * x:.1f} %' for x in rms)}")
    assert max(rms) > 0.03

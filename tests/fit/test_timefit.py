"""The time-domain k1 fit against simulated passes of known soil."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.fit.timefit import NEAR_BAND, TRACK_CORRELATION_S, fit_k1
from pipeline.model import omega_n3
from pipeline.model.tolerances import calibrated

from .conftest import sample_arrays
from .simpass import simulate_pass


def _fit(sp, excitation=None, valid=None, segments=None, k1_init="near", **kw):
    th, w, dw = sample_arrays(sp, excitation)
    valid = np.ones(sp.t_s.size, bool) if valid is None else valid
    init = sp.k1_n_per_m * 1.12 if k1_init == "near" else k1_init
    lag_std = excitation.pickup_lag_std_s if excitation is not None else 0.0
    # the machine file exact, the sensor's gain free under its prior: the
    # interval is then the data's alone
    return fit_k1(calibrated(sp.machine, drum_gain=0.02), sp.t_s, sp.drum, valid, th, w, dw,
                  segments or sp.segments, init, lag_std_s=kw.pop("lag_std_s", lag_std), **kw)


@pytest.mark.parametrize("which", ["sim_pass", "stiff_pass"])
def test_true_excitation_recovers_k1_and_c1(which, request):
    sp = request.getfixturevalue(which)
    f = _fit(sp)
    assert f.converged
    assert abs(f.k1_n_per_m / sp.k1_n_per_m - 1) < 2e-3
    assert abs(f.c1_ns_per_m / sp.c1_ns_per_m - 1) < 2e-2
    assert f.k1_low_n_per_m < sp.k1_n_per_m < f.k1_high_n_per_m
    # an interval is a fraction of a percent wide, not a blanket
    assert (f.k1_high_n_per_m - f.k1_low_n_per_m) / sp.k1_n_per_m < 0.01
    zeta = sp.c1_ns_per_m / (2 * np.sqrt(sp.k1_n_per_m * sp.machine.m1_kg))
    assert f.zeta1 == pytest.approx(zeta, rel=0.02)


def test_degraded_pickup_excitation_stays_within_half_a_percent(sim_pass):
    rng = np.random.default_rng(3)
    ex = sim_pass.excitation_degraded(rng, lag_s=0.045)
    f = _fit(sim_pass, ex)
    assert f.converged
    assert abs(f.k1_n_per_m / sim_pass.k1_n_per_m - 1) < 5e-3


def test_time_base_error_is_fitted_as_a_lag_correction(stiff_pass):
    """The excitation's time base trails the truth by 8 ms. With the time base held,
    run-up and run-down are biased opposite ways; fitted jointly, the lag comes
    back and k1 is right."""
    sp = stiff_pass
    delay = 0.008
    th = np.interp(sp.t_s - delay, sp.t_s, sp.theta_rad)
    w = np.interp(sp.t_s - delay, sp.t_s, sp.omega_rad_s)
    dw = np.interp(sp.t_s - delay, sp.t_s, sp.domega_rad_s2)
    v = np.ones(sp.t_s.size, bool)
    up_fixed = fit_k1(sp.machine, sp.t_s, sp.drum, v, th, w, dw, [sp.run_up], 6.5e7)
    down_fixed = fit_k1(sp.machine, sp.t_s, sp.drum, v, th, w, dw, [sp.run_down], 6.5e7)
    # a lagging speed reads low on run-up, so the resonance seems lower, and high
    # on run-down
    assert up_fixed.k1_n_per_m < sp.k1_n_per_m * 0.995
    assert down_fixed.k1_n_per_m > sp.k1_n_per_m * 1.005
    both = fit_k1(sp.machine, sp.t_s, sp.drum, v, th, w, dw, sp.segments, 6.5e7, lag_std_s=0.01)
    assert both.lag_correction_s == pytest.approx(delay, abs=1.5e-3)
    assert abs(both.k1_n_per_m / sp.k1_n_per_m - 1) < 1.5e-3
    assert both.k1_low_n_per_m < sp.k1_n_per_m < both.k1_high_n_per_m


def test_gap_of_invalid_samples_is_masked(sim_pass):
    sp = sim_pass
    acc = sp.drum.copy()
    valid = np.ones(acc.size, bool)
    i0 = np.searchsorted(sp.t_s, 0.5 * sum(sp.run_up))
    acc[i0:i0 + 150] = np.nan
    valid[i0:i0 + 150] = False
    acc[i0 + 400:i0 + 420] = 1e4  # garbage, flagged invalid
    valid[i0 + 400:i0 + 420] = False
    th, w, dw = sample_arrays(sp)
    f = fit_k1(sp.machine, sp.t_s, acc, valid, th, w, dw, sp.segments, 2.2e7)
    assert abs(f.k1_n_per_m / sp.k1_n_per_m - 1) < 3e-3
    full = _fit(sp)
    assert f.n_frames_used < full.n_frames_used


def test_without_a_first_guess_the_broad_search_finds_k1():
    sp = simulate_pass(4e7, 0.12, seed=21)
    f = _fit(sp, k1_init=None)
    assert abs(f.k1_n_per_m / sp.k1_n_per_m - 1) < 3e-3


def test_far_first_guess_is_pulled_back_by_the_coarse_grid(sim_pass):
    f = _fit(sim_pass, k1_init=sim_pass.k1_n_per_m * 1.5)
    assert abs(f.k1_n_per_m / sim_pass.k1_n_per_m - 1) < 2e-3


def test_no_usable_segment_gives_none(sim_pass):
    sp = sim_pass
    assert _fit(sp, segments=[(sp.steady[0], sp.steady[0] + 0.05)]) is None
    # a run-up that stays below half of omega_n3 holds nothing to fit
    assert _fit(sp, segments=[(sp.run_up[0], sp.run_up[0] + 0.6)]) is None


def test_noise_widens_the_interval_honestly():
    quiet = _fit(simulate_pass(2e7, 0.2, noise_mps2=0.2, seed=5))
    loud = _fit(simulate_pass(2e7, 0.2, noise_mps2=2.0, seed=5))
    assert loud.k1_rel_std > 4 * quiet.k1_rel_std
    assert loud.k1_low_n_per_m < 2e7 < loud.k1_high_n_per_m


def test_tracking_error_widens_the_interval_by_its_propagated_share(sim_pass):
    sp = sim_pass
    th, w, dw = sample_arrays(sp)
    v = np.ones(sp.t_s.size, bool)
    m = calibrated(sp.machine, drum_gain=0.02)
    plain = fit_k1(m, sp.t_s, sp.drum, v, th, w, dw, sp.segments, 2.2e7)
    rel = 2e-3  # 0.2 % frequency uncertainty
    tracked = fit_k1(m, sp.t_s, sp.drum, v, th, w, dw, sp.segments, 2.2e7,
                     omega_std_rad_s=rel * np.maximum(w, 1.0))
    assert tracked.k1_n_per_m == plain.k1_n_per_m
    extra = np.sqrt(tracked.k1_rel_std**2 - plain.k1_rel_std**2)
    # k1 ~ omega_n3^2: a frequency error eps across the resonance band moves k1 by
    # 2 eps; eps is the stated error averaged over the band's crossing time, and
    # run-up and run-down average once more
    wn3 = omega_n3(sp.machine, sp.k1_n_per_m)
    t_near = np.count_nonzero(np.abs(w / wn3 - 1) <= NEAR_BAND) / sp.rate_hz / 2
    expected = 2 * rel * np.sqrt(TRACK_CORRELATION_S / t_near) / np.sqrt(2)
    assert 0.5 * expected < extra < 2.0 * expected
    assert "tracking error" in tracked.interval_method


def test_grid_vertex_is_the_minimum_of_a_parabola():
    from pipeline.fit.search import parabola_vertex as _vertex

    x = np.log(np.array([0.06, 0.15, 0.3]))  # unevenly spaced, as the zeta grid
    cost = 3.0 * (x - np.log(0.12)) ** 2 + 1.0
    assert _vertex(x, cost, 1) == pytest.approx(np.log(0.12), abs=1e-12)
    assert _vertex(x, cost, 0) == x[0]  # an edge stays put
    assert _vertex(x, -cost, 1) == x[1]  # a maximum is no start
    far = 3.0 * (x - 5.0) ** 2
    assert _vertex(x, far, 1) == x[2]  # kept between the neighbours


def test_reweighted_start_is_the_exact_optimum_of_a_linear_problem():
    """For residuals linear in p, one Gauss-Newton step from the unit-weight
    optimum lands on the optimum with the data rows divided by the weight."""
    from types import SimpleNamespace

    from pipeline.fit.search import reweighted_start as _reweighted_start

    rng = np.random.default_rng(5)
    A = rng.standard_normal((40, 3))
    y = rng.standard_normal(40)
    prior = np.array([[0.0, 0.0, 1.0 / 0.01]])  # the lag prior row

    def solution(w):
        J = np.vstack([A / w, prior])
        r0 = np.append(-y / w, 0.0)
        p = np.linalg.lstsq(J, -r0, rcond=None)[0]
        return p, J, J @ p + r0

    p1, J1, r1 = solution(1.0)
    sol = SimpleNamespace(x=p1, jac=J1, fun=r1)
    start = _reweighted_start(sol, 40, 3.7, [-10.0] * 3, [10.0] * 3)
    np.testing.assert_allclose(start, solution(3.7)[0], rtol=1e-10, atol=1e-12)


def test_steady_start_from_the_modes_is_the_phasor_solution():
    """The simulation's starting state summed over the modes equals the steady
    phasor ``(K - w^2 M + i w C) X = [m0r w^2, 0, 0]`` solved directly."""
    from pipeline.fit.drum_model import steady_state0 as _steady_state0
    from pipeline.model import Machine, modal_state_space

    m = Machine.paper()
    m = Machine(**{**m.__dict__, "c2_ns_per_m": 1e4, "c3_ns_per_m": 1e4})
    for k1, c1, theta0, omega0 in ((2e7, 3e4, 0.3, 120.0), (6e7, 1e5, 2.0, 40.0),
                                   (1e7, 1e4, -1.0, 264.0)):
        direct = _steady_state0(m, k1, c1, theta0, omega0)
        modal = _steady_state0(m, k1, c1, theta0, omega0, modal_state_space(m, k1, c1))
        np.testing.assert_allclose(modal, direct, rtol=0, atol=1e-12 * np.max(np.abs(direct)))
    assert _steady_state0(m, 2e7, 3e4, 0.0, 0.5, modal_state_space(m, 2e7, 3e4)) is None

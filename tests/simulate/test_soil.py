"""Soil varying along a pass: the builders, and the simulated response on it
against the model's steady frequency response on each side of a change."""

import numpy as np
import pytest

from pipeline.model import Machine, steady_response
from pipeline.simulate.profiles import PassSpec, soil_damping_ns_per_m
from pipeline.simulate.run import simulate_run
from pipeline.simulate.sensors import SensorSpec
from pipeline.simulate.soil import Gradient, RandomField, SoftSpot, Step

T0_NS = 1_780_300_800_000_000_000
QUIET = SensorSpec(accel_noise_mps2=(0.0, 0.0, 0.0), engine_tone_mps2=(0.0, 0.0, 0.0),
                   accel_bias_mps2=(0.0, 0.0, 0.0), accel_bits=24)


def damped_paper():
    return Machine(**{**Machine.paper().__dict__, "c2_ns_per_m": 1e4, "c3_ns_per_m": 1e4})


def _amplitude(t, y, w):
    g = np.stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)], axis=1)
    c = np.linalg.lstsq(g, y, rcond=None)[0]
    return np.hypot(c[0], c[1])


def _spec(**kw):
    base = dict(k1_n_per_m=2e7, zeta=0.15, omega_op_rad_s=264.0, idle_before_s=1.0,
                run_up_s=2.0, steady_s=10.0, run_down_s=2.0, wander_frac=0.0)
    return PassSpec(**{**base, **kw})


@pytest.mark.parametrize("contact", ["bilateral", "unilateral"])
def test_a_constant_factor_is_the_homogeneous_soil(contact):
    m = damped_paper()
    kw = dict(steady_s=2.0) if contact == "unilateral" else {}
    a, ta = simulate_run(m, [_spec(**kw)], QUIET, seed=3, t0_ns=T0_NS, contact=contact)
    b, tb = simulate_run(m, [_spec(k1_factor=lambda t: np.ones_like(t), **kw)], QUIET, seed=3,
                         t0_ns=T0_NS, contact=contact)
    x = a.channels["drum_accel"].values.astype(float)
    y = b.channels["drum_accel"].values.astype(float)
    # piece by piece only the hold's end samples differ: far below its own 1e-5 error
    assert np.max(np.abs(x - y)) <= 2e-6 * np.max(np.abs(x))
    track = tb["passes"][0]["k1_track"]
    assert np.all(np.asarray(track["k1_n_per_m"]) == 2e7)


# unilateral on soil soft enough that the drum keeps contact: the linear model holds
@pytest.mark.parametrize(("contact", "k1_before"), [("bilateral", 2e7), ("unilateral", 1e7)])
def test_a_step_in_k1_gives_the_steady_amplitude_of_each_side(contact, k1_before):
    m = damped_paper()
    v = 1.1
    # step at 6 s of travel from the run-up start: 4 s into the 10 s steady part
    spec = _spec(k1_n_per_m=k1_before, k1_factor=Step(1.0, 1.6, 6.0 * v, v),
                 travel_speed_m_s=v)
    rec, truth = simulate_run(m, [spec], QUIET, seed=4, t0_ns=T0_NS, contact=contact)
    p = truth["passes"][0]
    assert p["lifted_time_s"] == 0.0
    run_up0, (s0, s1) = p["run_up_s"][0], p["steady_s"]
    ch = rec.channels["drum_accel"]
    t = ch.times_s()
    y = ch.values.astype(float)
    w = spec.omega_op_rad_s
    got, want = [], []
    for k1, (a, b) in ((k1_before, (s0 + 2.0, run_up0 + 6.0)),
                       (1.6 * k1_before, (run_up0 + 8.0, s1))):
        sel = (t >= a) & (t < b)
        got.append(_amplitude(t[sel], y[sel], w))
        c1 = soil_damping_ns_per_m(k1, spec.zeta, m.m1_kg)
        want.append(abs(steady_response(m, k1, w, c1).accel("drum")[0]))
    print(f"\n{contact}: drum amplitude before/after the step {got[0]:.3f}/{got[1]:.3f} "
          f"m/s^2, model {want[0]:.3f}/{want[1]:.3f}")
    assert got[0] == pytest.approx(want[0], rel=3e-3)
    assert got[1] == pytest.approx(want[1], rel=3e-3)
    assert abs(got[1] / got[0] - 1) > 0.02  # the step shows: the check can fail


def test_the_truth_track_follows_the_soil_along_the_pass():
    m = damped_paper()
    v = 4.0 / 3.6
    spot = SoftSpot(0.4, 3.0, 8.0, v, edge_m=0.5)
    rec, truth = simulate_run(m, [_spec(k1_factor=spot, travel_speed_m_s=v)], QUIET,
                              seed=5, t0_ns=T0_NS)
    p = truth["passes"][0]
    tr = {k: np.asarray(x) for k, x in p["k1_track"].items() if k in
          ("t_s", "k1_n_per_m", "c1_ns_per_m", "x_m")}
    assert np.all(np.diff(tr["t_s"]) <= 0.05 + 1e-12)
    assert tr["t_s"][0] == pytest.approx(p["t_start_s"])
    assert tr["t_s"][-1] == pytest.approx(p["t_end_s"], abs=0.05)
    np.testing.assert_allclose(tr["x_m"], v * (tr["t_s"] - p["run_up_s"][0]))
    np.testing.assert_allclose(tr["c1_ns_per_m"],
                               2 * 0.15 * np.sqrt(tr["k1_n_per_m"] * m.m1_kg))
    low = tr["k1_n_per_m"] < 0.8 * 2e7   # below half depth: the spot's length at half depth
    assert tr["x_m"][low].max() - tr["x_m"][low].min() == pytest.approx(3.0, abs=0.1)
    assert tr["k1_n_per_m"].min() == pytest.approx(0.6 * 2e7)
    assert p["k1_track"]["factor"]["kind"] == "soft_spot"


def test_builders_give_the_soil_they_name():
    v = 1.5
    g = Gradient(0.85, 1.15, 2.0, 17.0, v)
    assert g(np.array([0.0, 2.0 / v, 9.5 / v, 17.0 / v, 30.0])) == pytest.approx(
        [0.85, 0.85, 1.0, 1.15, 1.15])
    st = Step(1.0, 0.5, 3.0, v, edge_m=1.0)
    assert st(np.array([2.5 / v, 3.0 / v, 3.5 / v])) == pytest.approx([1.0, 0.75, 0.5])
    sharp = SoftSpot(0.4, 3.0, 10.0, v)
    assert sharp(np.array([8.49, 8.51, 11.49, 11.51]) / v) == pytest.approx([1, 0.6, 0.6, 1])
    with pytest.raises(ValueError, match="edge"):
        SoftSpot(0.4, 1.0, 5.0, v, edge_m=2.0)


def test_random_field_has_its_spread_and_correlation_length():
    v, corr, sigma = 1.0, 5.0, 0.1
    x = np.arange(0.0, 20000.0, 0.5)
    lg = np.log(RandomField(sigma, corr, v, seed=9)(x / v))
    lg -= lg.mean()
    std = lg.std()
    lag = int(corr / 0.5)
    rho = np.mean(lg[:-lag] * lg[lag:]) / std**2
    print(f"\nrandom field: log std {std:.4f} (asked {sigma}), correlation at L {rho:.3f} "
          f"(Gaussian: {np.exp(-0.5):.3f})")
    assert std == pytest.approx(sigma, rel=0.1)
    assert rho == pytest.approx(np.exp(-0.5), abs=0.08)
    again = RandomField(sigma, corr, v, seed=9)(np.array([1.0, 2.0]))
    other = RandomField(sigma, corr, v, seed=10)(np.array([1.0, 2.0]))
    assert np.array_equal(again, RandomField(sigma, corr, v, seed=9)(np.array([1.0, 2.0])))
    assert not np.allclose(again, other)


def test_a_factor_that_is_not_positive_is_refused_with_its_time():
    bad = _spec(k1_factor=lambda t: np.where(t > 3.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="t = "):
        simulate_run(damped_paper(), [bad], QUIET, seed=1, t0_ns=T0_NS)


def test_a_pass_marked_steady_has_neither_run_up_nor_run_down():
    m = damped_paper()
    specs = [_spec(), _spec(k1_n_per_m=3e7, marked_span="steady")]
    rec, truth = simulate_run(m, specs, QUIET, seed=6, t0_ns=T0_NS)
    p1, p2 = truth["passes"]
    start = next(mk.t_s for mk in rec.pass_markers if mk.pass_no == 2 and mk.event == "start")
    end = next(mk.t_s for mk in rec.pass_markers if mk.pass_no == 2 and mk.event == "end")
    a, b = p2["vibration_s"]
    assert a + 2.0 < start < end < b - 2.0  # the run-up and run-down lie outside
    assert p2["run_up_s"] is None and p2["run_down_s"] is None
    assert p2["steady_s"] == [start, end] and p2["k1_evidence"] is None
    assert p2["expected_status"] == "not_identifiable"  # no sweep, no pulse
    assert p1["expected_status"] == "ok" and p1["k1_evidence"] == "sweep"


def test_a_gradient_meets_different_soil_at_the_two_crossings():
    m = damped_paper()
    v = 1.1
    # 0.85 k1 at the run-up start to 1.15 k1 at the run-down end
    grad = Gradient(0.85, 1.15, 0.0, 14.0 * v, v)
    rec, truth = simulate_run(m, [_spec(k1_factor=grad, travel_speed_m_s=v)], QUIET, seed=7,
                              t0_ns=T0_NS)
    p = truth["passes"][0]
    up, down = p["k1_at_crossings_n_per_m"]
    # the crossings lie inside the run-up and the run-down: k1 between their soils
    assert 0.85 * 2e7 < up < grad(2.0) * 2e7 < 1.15 * 2e7
    assert grad(12.0) * 2e7 < down < 1.15 * 2e7
    assert p["expected_status"] == "model_misfit"

"""fit_pass: statuses, the contract row and the site-engineer columns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.fit import fit_pass
from pipeline.model import natural_modes, steady_response
from pipeline.results.fit import CONTRACT_COLUMNS, STATUSES

from .simpass import simulate_pass
from .stages import quality, stage_results


@pytest.fixture(scope="module")
def ok_result(request):
    sp = simulate_pass(2e7, 0.15, seed=11)
    return sp, fit_pass(**stage_results(sp))


def test_ok_pass_row_has_contract_columns_first_and_the_truth(ok_result):
    sp, r = ok_result
    assert r.status == "ok" and r.message == ""
    assert tuple(r.row)[:len(CONTRACT_COLUMNS)] == CONTRACT_COLUMNS
    assert r.row["status"] in STATUSES
    assert abs(r.row["k1_n_per_m"] / sp.k1_n_per_m - 1) < 2e-3
    assert r.row["k1_low_n_per_m"] < sp.k1_n_per_m < r.row["k1_high_n_per_m"]
    assert r.row["c1_ns_per_m"] == pytest.approx(sp.c1_ns_per_m, rel=0.03)
    wn = natural_modes(sp.machine, sp.k1_n_per_m).omega_n_rad_s
    for j in range(3):
        assert r.row[f"omega_n{j + 1}_rad_s"] == pytest.approx(wn[j], rel=1e-3)
    assert r.row["omega_op_rad_s"] == pytest.approx(sp.omega_op_rad_s, rel=1e-6)
    assert r.fitted_curve is not None


def test_operating_amplitudes_and_isolation_match_the_model(ok_result):
    sp, r = ok_result
    ss = steady_response(sp.machine, sp.k1_n_per_m, np.array([sp.omega_op_rad_s]),
                         sp.c1_ns_per_m)
    assert r.row["a1_op_mm"] == pytest.approx(abs(ss.x1_m[0]) * 1e3, rel=0.01)
    assert r.row["ax_op_mm"] == pytest.approx(abs(ss.x_m[0]) * 1e3, rel=0.05)
    assert r.row["aphi_op_rad"] == pytest.approx(abs(ss.phi_rad[0]), rel=0.05)
    assert r.row["isolation_pct"] == pytest.approx(ss.isolation_pct[0], abs=0.2)


def test_advice_columns(ok_result):
    sp, r = ok_result
    wn3 = natural_modes(sp.machine, sp.k1_n_per_m).omega_n3_rad_s
    assert r.row["operating_ratio"] == pytest.approx(1.8, rel=2e-3)
    assert r.row["post_resonance_ok"] is True
    assert r.row["recommended_rpm"] == pytest.approx(2 * wn3 * 60 / (2 * np.pi), rel=2e-3)
    assert r.row["low_modes_in_band"] is True
    assert r.row["isolation_ok"] is True
    assert "vpm" in r.row["advice"] and "Hz" in r.row["advice"]


def test_one_dof_readings_show_the_multibody_correction(ok_result):
    sp, r = ok_result
    # m1 omega_peak^2 ignores the chassis: it reads stiffer than k1 (mount spring
    # in parallel, sweep-shifted peak); it must still be near k1, not arbitrary
    assert 1.02 * sp.k1_n_per_m < r.row["k1_sdof_n_per_m"] < 1.3 * sp.k1_n_per_m
    assert r.row["k1_contact_n_per_m"] != pytest.approx(r.row["k1_n_per_m"], rel=1e-3)


def test_incomplete_pass():
    sp = simulate_pass(2e7, 0.15, seed=2)
    s = stage_results(sp, window={"incomplete": True, "run_down": None})
    r = fit_pass(**s)
    assert r.status == "incomplete"
    assert math.isnan(r.row["k1_n_per_m"])
    assert "ends inside the pass" in r.message


def test_bad_data_takes_the_quality_reason():
    sp = simulate_pass(2e7, 0.15, seed=2)
    s = stage_results(sp)
    s["quality"] = quality(True, "sim.mcap: drum_accel: 40 % of the samples are NaN")
    r = fit_pass(**s)
    assert r.status == "bad_data"
    assert r.message == "sim.mcap: drum_accel: 40 % of the samples are NaN"
    assert math.isnan(r.row["k1_n_per_m"])


def test_loss_of_contact_from_the_indicator_says_when():
    sp = simulate_pass(2e7, 0.15, seed=2)
    t_lift = sp.steady[0] + 0.5
    r = fit_pass(**stage_results(sp, liftoff_from_s=t_lift))
    assert r.status == "loss_of_contact"
    assert math.isnan(r.row["k1_n_per_m"])
    assert f"t={t_lift:.1f}" in r.message
    # the linear k1 is kept only as a flagged extra column
    assert np.isfinite(r.row["k1_linear_n_per_m"])


def test_sweep_not_crossing_the_resonance_is_not_identifiable():
    sp = simulate_pass(4e7, 0.15, op_ratio=1.08, seed=4)
    r = fit_pass(**stage_results(sp))
    assert r.status == "not_identifiable"
    assert math.isnan(r.row["k1_n_per_m"])
    assert "not crossed" in r.message
    # nor a 1-DOF reading the data do not support
    assert math.isnan(r.row["k1_sdof_n_per_m"])


def test_very_brief_crossing_is_not_identifiable_with_an_honest_interval():
    sp = simulate_pass(2e7, 0.15, t_up_s=0.3, t_down_s=0.3, seed=3)
    r = fit_pass(**stage_results(sp))
    assert r.status == "not_identifiable"
    assert "near the resonance" in r.message
    assert r.row["k1_low_n_per_m"] < sp.k1_n_per_m < r.row["k1_high_n_per_m"]


def test_pass_without_sweeps_is_not_identifiable():
    sp = simulate_pass(2e7, 0.15, seed=2)
    s = stage_results(sp, window={"run_up": None, "run_down": None})
    r = fit_pass(**s)
    assert r.status == "not_identifiable"
    assert math.isnan(r.row["k1_n_per_m"])


def test_gap_in_the_drum_channel_still_fits():
    sp = simulate_pass(2e7, 0.15, seed=6)
    mid = 0.5 * sum(sp.run_down)
    r = fit_pass(**stage_results(sp, nan_span_s=(mid, mid + 0.2)))
    assert r.status == "ok"
    assert abs(r.row["k1_n_per_m"] / sp.k1_n_per_m - 1) < 3e-3


def test_model_liftoff_prediction_is_a_warning_not_a_status():
    # stiff soil at a high operating speed: |k1 x1| exceeds the static drum load
    sp = simulate_pass(6e7, 0.15, op_ratio=1.6, seed=8)
    r = fit_pass(**stage_results(sp))
    assert r.status == "ok"
    assert any("static drum load" in w for w in r.warnings)
    soft = fit_pass(**stage_results(simulate_pass(1e7, 0.15, seed=8)))
    assert soft.status == "ok" and not soft.warnings

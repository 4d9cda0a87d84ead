"""The damping law's pieces against closed forms (``pipeline.fit.damping_law``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.fit.damping_law import (
    LAW_DECIDED_CHI2,
    bracketed,
    delay_posterior,
    hysteretic_c1,
    lane_c1,
    law_k1,
    law_verdict,
)
from pipeline.model import Machine, drum_dynamic_stiffness, omega_n3


def test_the_loss_factor_reading_keeps_the_steady_amplitude():
    """Same |k1 + i omega c1 + D| at the operating speed, softer above resonance."""
    m = Machine.paper()
    k, c1, w = 2e7, 6e4, 264.0
    k_loss = law_k1(m, k, c1, w)
    d = complex(np.ravel(drum_dynamic_stiffness(m, w))[0])
    c_loss = float(np.ravel(hysteretic_c1(m, c1, w, k))[0])
    before = abs(k + 1j * w * c1 + d)
    after = abs(k_loss + 1j * w * c_loss + d)
    assert after == pytest.approx(before, rel=1e-9)
    assert k_loss < k


def test_a_loss_factor_is_the_dashpot_at_resonance():
    m = Machine.paper()
    w_r = omega_n3(m, 3e7)
    assert float(hysteretic_c1(m, 4e4, w_r, 3e7)) == pytest.approx(4e4)
    assert float(hysteretic_c1(m, 4e4, 3 * w_r, 3e7)) == pytest.approx(4e4 / 3)


def test_constant_zeta_along_the_lane():
    # c1 = 2 zeta sqrt(k1 m1): twice as stiff, sqrt(2) the damping
    assert float(lane_c1(1e4, 4e7, 2e7)) == pytest.approx(1e4 * math.sqrt(2.0))
    assert float(lane_c1(1e4, 4e7, 2e7, p=0.0)) == pytest.approx(1e4)


def test_brackets_move_the_side_they_reach():
    lo, hi = bracketed(10.0, 9.0, 11.0, 8.0)
    assert (lo, hi) == (pytest.approx(7.2), pytest.approx(11.0))
    lo, hi = bracketed(10.0, 9.0, 11.0, 12.0, float("nan"))
    assert (lo, hi) == (pytest.approx(9.0), pytest.approx(13.2))


def test_the_delay_of_a_law_range_above_the_floor_is_uniform():
    # both readings late, a small sigma: the uniform's mean and spread
    m, sd, excluded = delay_posterior(2e-4, 8e-4, 1e-6, 0.0)
    assert m == pytest.approx(5e-4, rel=1e-3)
    assert sd == pytest.approx(6e-4 / math.sqrt(12.0), rel=1e-2)
    assert not excluded


def test_the_floor_cuts_what_no_pickup_does():
    m, sd, excluded = delay_posterior(-6e-4, 2e-4, 1e-6, 0.0)
    assert m == pytest.approx(1e-4, rel=1e-2)  # uniform on [0, 0.2 ms]
    assert excluded


def test_a_phase_off_for_another_reason_stands_as_measured():
    # the whole range far below the floor: the sensor's phase, not a law
    m, _, excluded = delay_posterior(-3e-3, -2.8e-3, 1e-5, 0.0)
    assert m == pytest.approx(-2.9e-3, rel=1e-2)
    assert not excluded


@pytest.mark.parametrize("cost, verdict", [(LAW_DECIDED_CHI2, "viscous"),
                                           (-LAW_DECIDED_CHI2, "loss_factor"), (0.0, "either")])
def test_the_law_verdict(cost, verdict):
    assert law_verdict({"cost": 100.0 + cost, "cost_viscous": 100.0}) == verdict
    assert law_verdict({}) == ""

"""Operating advice never asks for lift-off, nor for more speed on a drum that
already lifts off, nor for more than the machine's top speed."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pipeline.fit.advice import operating_advice
from pipeline.fit.readings import OperatingPoint, dynamic_soil_force_n
from pipeline.model import Machine, omega_n3


def _op(w):
    return OperatingPoint(w, 1e-3, 2e-5, 1e-6)


def test_stiff_soil_is_not_sent_to_twice_its_resonance():
    m = Machine.paper()
    k1, c1 = 6e7, 2 * 0.1 * math.sqrt(6e7 * m.m1_kg)
    w_op = 1.3 * omega_n3(m, k1)
    twice = 2 * omega_n3(m, k1)
    # the paper's rule alone would ask for 2 omega_n3, where the eccentric force is
    # several times the static drum load
    assert m.m0r_kgm * twice**2 > 4 * m.static_drum_load_n
    adv = operating_advice(m, k1, c1, _op(w_op), lifting=False)
    # every speed above omega_op already lifts the drum off in the model
    assert dynamic_soil_force_n(m, k1, c1, w_op * 1.05) > m.static_drum_load_n
    assert math.isnan(adv["recommended_rpm"])
    assert "no higher speed keeps the drum on the soil" in adv["advice"]
    assert "Hz" in adv["advice"] and "vpm" in adv["advice"]


def test_a_raise_stops_where_the_drum_would_lift_off():
    m = Machine.paper()
    for k1 in np.geomspace(1e7, 6e7, 26):
        c1 = 2 * 0.15 * math.sqrt(k1 * m.m1_kg)
        adv = operating_advice(m, k1, c1, _op(1.3 * omega_n3(m, k1)), lifting=False)
        rec = adv["recommended_rpm"]
        if np.isfinite(rec):
            w = rec * 2 * math.pi / 60
            assert dynamic_soil_force_n(m, k1, c1, w) <= m.static_drum_load_n * (1 + 1e-9)
            assert w <= 2 * omega_n3(m, k1) * (1 + 1e-9)


def test_a_drum_that_lifts_off_is_never_told_to_speed_up():
    m = Machine.paper()
    adv = operating_advice(m, 2e7, 3e4, _op(150.0), lifting=True)
    assert math.isnan(adv["recommended_rpm"])
    assert "do not raise the speed" in adv["advice"]


def test_the_top_speed_is_respected():
    m = dataclasses.replace(Machine.paper(), rpm_max=1500.0)
    k1, c1 = 1e7, 2 * 0.2 * math.sqrt(1e7 * m.m1_kg)
    adv = operating_advice(m, k1, c1, _op(1.2 * omega_n3(m, k1)), lifting=False)
    rec = adv["recommended_rpm"]
    assert math.isnan(rec) or rec <= 1500.0 + 1e-9

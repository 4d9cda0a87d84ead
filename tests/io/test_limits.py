"""Values no sensor of the machine can give: the bounds, and their masking."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.io.limits import (
    DEFAULT_ACCEL_LIMIT_MPS2,
    DEFAULT_RPM_LIMIT,
    limits_for,
    mask_absurd,
)
from pipeline.model import Machine
from pipeline.recording import FLAG_ABSURD, FLAG_CLIPPED, Channel, Recording, SpeedSeries


def _rec(values, rpm, machine=None) -> Recording:
    v = np.asarray(values, np.float32)
    ch = Channel("drum_accel", 0.0, 100.0, v, np.zeros(v.size, np.uint8))
    t = np.arange(len(rpm)) * 0.1
    return Recording("x.mcap", "x.mcap", "", "mcap", 0, machine or Machine.paper(), "test",
                     {"drum_accel": ch}, SpeedSeries(t, np.asarray(rpm, float)))


def test_bounds_follow_the_declarations():
    paper = limits_for(Machine.paper())
    assert paper.accel_mps2["drum_accel"][0] == DEFAULT_ACCEL_LIMIT_MPS2
    assert paper.rpm[0] == DEFAULT_RPM_LIMIT
    declared = dataclasses.replace(Machine.paper(), drum_range_mps2=200.0, rpm_max=3000.0)
    lim = limits_for(declared)
    assert lim.accel_mps2["drum_accel"][0] == pytest.approx(204.0)
    assert lim.accel_mps2["frame_front_accel"][0] == DEFAULT_ACCEL_LIMIT_MPS2
    assert lim.rpm[0] == pytest.approx(3300.0)
    # a machine driving harder than 500 g / 10 gets 10 times its drive
    strong = dataclasses.replace(Machine.paper(), m0r_kgm=100.0)
    w = DEFAULT_RPM_LIMIT * 2 * np.pi / 60
    assert limits_for(strong).accel_mps2["drum_accel"][0] == pytest.approx(10 * 100 * w**2 / 2000)


def test_absurd_samples_masked_and_the_rail_they_hid_found():
    v = [1.0, 2.0, 50.0, 50.0, 50.0, 3.0, 1e9, -2.0, 50.0, 1.0]  # a rail at 50 under 1e9
    rec = _rec(v, [100.0, -5.0, 7000.0, 2000.0])
    mask_absurd(rec)
    ch = rec.channels["drum_accel"]
    assert np.flatnonzero(ch.flags & FLAG_ABSURD).tolist() == [6] and np.isnan(ch.values[6])
    assert np.flatnonzero(ch.flags & FLAG_CLIPPED).tolist() == [2, 3, 4]
    assert np.isnan(rec.speed.rpm).tolist() == [False, True, True, False]
    text = [str(w) for w in rec.warnings]
    assert any("1 absurd sample(s) masked (|a| up to 1e+09 m/s^2" in w and "at t=0.060 s" in w
               for w in text)
    assert any("3 sample(s) clipped at the rail (50 m/s^2)" in w for w in text)
    assert any("1 negative speed sample(s) masked (-5 rpm" in w for w in text)
    assert any("1 absurd speed sample(s) masked (7000 rpm; above 6000 rpm" in w for w in text)

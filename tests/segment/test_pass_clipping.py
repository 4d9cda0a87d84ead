"""Clipping judged per pass: a rail met in one pass only, one-sample flat tops,
the declared sensor range; the good samples beside stay valid."""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.model import Machine
from pipeline.recording import FLAG_CLIPPED, Channel, PassWindow, Recording
from pipeline.segment import pass_quality

RATE_HZ = 1000.0
F_HZ = 41.7
PASS_1 = PassWindow(1, 0.0, 10.0, None, None, None)
PASS_2 = PassWindow(2, 10.0, 20.0, None, None, None)


def _recording(amp_2: float, rail: float, machine=None) -> tuple[Recording, np.ndarray]:
    """20 s of drum: pass 1 at 30 m/s^2 peak, pass 2 at ``amp_2`` clipped at
    ``rail`` (the sensor's rail, so the whole channel clips there). Returns the
    recording and the samples truly at the rail. Its flags are a read-only
    view, as a compacted channel's are."""
    rng = np.random.default_rng(3)
    t = np.arange(int(20 * RATE_HZ)) / RATE_HZ
    amp = np.where(t < 10.0, 30.0, amp_2)
    x = amp * np.sin(2 * np.pi * F_HZ * t) + 0.05 * rng.standard_normal(t.size)
    truth = np.abs(x) >= rail
    v = np.clip(x, -rail, rail).astype(np.float32)
    flags = np.broadcast_to(np.uint8(0), v.shape)
    ch = Channel("drum_accel", 0.0, RATE_HZ, v, flags)
    rec = Recording(source="clip.mcap", path="", sha256="", format="mcap", t0_ns=0,
                    machine=machine, machine_source="test", channels={"drum_accel": ch},
                    speed=None)
    return rec, truth


def test_a_rail_met_in_one_pass_only_is_masked_there_with_a_warning():
    rail = float(np.float32(40.0))
    rec, truth = _recording(40.1, rail)  # 0.25 % above the rail: one-sample tops
    q1 = pass_quality(rec, PASS_1)
    assert q1.warnings == () and q1.channel("drum_accel").clipped_frac == 0.0
    q2 = pass_quality(rec, PASS_2)
    flags = rec.channels["drum_accel"].flags
    found = (flags & FLAG_CLIPPED) != 0
    i2 = int(10 * RATE_HZ)
    print(f"\npass 2: {truth.sum()} samples at the rail, {found.sum()} masked; "
          f"{q2.warnings[0]}")
    assert np.array_equal(found, truth)  # exactly the samples at the rail
    assert not found[:i2].any() and (flags[~truth] == 0).all()  # the rest stays valid
    assert q2.channel("drum_accel").clipped_frac == truth[i2:].mean()
    w = q2.warnings[0]
    assert w.startswith("drum_accel:") and "t=10." in w and "-40, 40 m/s^2" in w
    assert "flat top(s) of 1 to 1 sample(s)" in w
    # judged again (as a pass's analysis may be): the same samples, the same words
    again = pass_quality(rec, PASS_2)
    assert again.warnings == q2.warnings
    assert np.array_equal((rec.channels["drum_accel"].flags & FLAG_CLIPPED) != 0, truth)
    # a few % of one-sample tops: not bad data by itself
    assert not q2.bad_data


def test_clipping_above_five_percent_of_the_pass_is_bad_data_naming_it():
    rec, truth = _recording(42.0, float(np.float32(40.0)))
    q = pass_quality(rec, PASS_2)
    frac = truth[int(10 * RATE_HZ):].mean()
    print(f"\n{100 * frac:.1f} % at the rail: {q.reason}")
    assert frac > 0.05 and q.bad_data and "clipped (at the sensor's rail)" in q.reason


def test_the_declared_range_finds_a_rail_met_at_few_peaks():
    """Only five cycles reach the range: too few for the recurrence rule, but
    the declared ``drum_range_mps2`` says those samples are at the rail."""
    m = dataclasses.replace(Machine.paper(), drum_range_mps2=40.0)
    rec, truth = _recording(30.0, 40.0, m)
    ch = rec.channels["drum_accel"]
    v = ch.values.copy()
    i = int(12 * RATE_HZ) + np.arange(0, 5 * 24, 24)  # five spikes to the rail
    v[i] = 40.0
    rec.channels["drum_accel"] = dataclasses.replace(ch, values=v)
    q = pass_quality(rec, PASS_2)
    found = (rec.channels["drum_accel"].flags & FLAG_CLIPPED) != 0
    assert set(np.flatnonzero(found)) == set(i)
    assert "the declared range 40 m/s^2" in q.warnings[0]

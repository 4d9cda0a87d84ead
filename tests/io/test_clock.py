"""The clock steps of counted channels, applied to the channels without a counter."""

from __future__ import annotations

import numpy as np

from pipeline.io.clock import clock_steps, correct_uncounted

T0 = 1_750_000_000_000_000_000
S = 1_000_000_000
HOUR = 3600 * S


class _Counted:
    def __init__(self, name, steps):
        self.name, self.clock_steps = name, steps


def test_one_step_seen_by_three_channels_is_one():
    chans = [_Counted(n, [(T0 + 8 * S + d, -HOUR + d)]) for n, d in
             (("drum_accel", 0), ("frame_front_accel", 3_000_000), ("frame_rear_accel", 0))]
    ((before, shift, names),) = clock_steps(chans)
    assert before == T0 + 8 * S and shift == -HOUR
    assert set(names) == {"drum_accel", "frame_front_accel", "frame_rear_accel"}


def test_dense_samples_are_corrected_from_the_step_on():
    truth = T0 + np.arange(0, 15 * S, S // 50)
    raw = np.where(truth >= T0 + 8 * S, truth - HOUR, truth)
    fixed, applied = correct_uncounted(raw, [(T0 + 8 * S, -HOUR, ("drum_accel",))])
    assert np.array_equal(fixed, truth)
    ((i, n, before, shift, _),) = applied
    assert i == np.argmax(truth >= T0 + 8 * S) and n == truth.size - i and shift == -HOUR


def test_sparse_events_follow_the_step_and_jitter_does_not():
    # pass events at 1.5 and 14.5 s, the clock set back at 8 s
    raw = np.array([T0 + 1_500_000_000, T0 + 14_500_000_000 - HOUR])
    fixed, _ = correct_uncounted(raw, [(T0 + 8 * S, -HOUR, ("drum_accel",))])
    assert fixed.tolist() == [T0 + 1_500_000_000, T0 + 14_500_000_000]
    # a pickup sample 20 ms late is not a step of an hour
    late = T0 + np.array([0, 40, 20, 60]) * 1_000_000
    same, applied = correct_uncounted(late, [(T0 + 8 * S, -HOUR, ("drum_accel",))])
    assert np.array_equal(same, late) and applied == []


def test_times_at_the_ends_of_int64_do_not_overflow():
    raw = np.array([2**63 - 1, -(2**63), 0, 2**63 - 1], dtype=np.int64)
    fixed, _ = correct_uncounted(raw, [(-(2**63) + 5, -HOUR, ("drum_accel",)),
                                       (2**63 - 10, -2 * HOUR, ("drum_accel",))])
    assert fixed.shape == raw.shape
    assert clock_steps([_Counted("drum_accel", [(0, -(2**63))])]) == []  # damage, not a step

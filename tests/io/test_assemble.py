"""Blocks to a uniform channel: gaps, NaN, clipping, bad timestamps, exact counts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from pipeline.io.assemble import BlockLog, assemble_channel, clip_mask
from pipeline.recording import FLAG_CLIPPED, FLAG_CONFLICT, FLAG_DROPPED, FLAG_NAN

T0 = 1_600_000_000_000_000_000
RATE = 1000.0
B = 100
NS = 1_000_000  # ns per sample at 1 kHz


def blocks(n_blocks=10, *, skip=(), t_shift=None, seq_of=None, rates=None, nan_at=()):
    """Blocks of B samples valued by their grid index (so placement is visible)."""
    log = BlockLog()
    for k in range(n_blocks):
        if k in skip:
            continue
        v = np.arange(k * B, (k + 1) * B, dtype=np.float32)
        for i in nan_at:
            if k * B <= i < (k + 1) * B:
                v[i - k * B] = np.nan
        t0 = T0 + k * B * NS + (t_shift(k) if t_shift else 0)
        log.add(t0, rates[k] if rates else RATE, seq_of(k) if seq_of else k, v)
    return log


def run(log):
    warnings = []
    built = assemble_channel("drum_accel", log, lambda m, t: warnings.append((m, t)))
    return built.channel(T0), warnings


def test_clean_blocks():
    ch, warns = run(blocks())
    assert len(ch) == 10 * B and ch.rate_hz == RATE and ch.t0_s == 0.0
    assert np.array_equal(ch.values, np.arange(1000, dtype=np.float32))
    assert not ch.flags.any()
    # The largest value is reached once: no clipping.
    assert warns == []


def test_gap_in_seq_is_dropped():
    ch, warns = run(blocks(skip=(2, 3, 7)))
    assert len(ch) == 1000
    assert ch.count(FLAG_DROPPED) == 300
    dropped = np.flatnonzero(ch.flags & FLAG_DROPPED)
    assert set(dropped) == set(range(200, 400)) | set(range(700, 800))
    ok = ch.flags == 0
    assert np.array_equal(ch.values[ok], np.flatnonzero(ok).astype(np.float32))
    assert any("200 sample(s)" in m and t == T0 + 200 * NS for m, t in warns)


def test_nan_samples_counted():
    ch, warns = run(blocks(nan_at=(0, 55, 56, 999)))
    assert ch.count(FLAG_NAN) == 4 and ch.count(FLAG_DROPPED) == 0
    assert np.isnan(ch.values[[0, 55, 56, 999]]).all()
    assert any("4 NaN/null" in m and t == T0 for m, t in warns)


def test_clipping_runs_at_the_rails():
    log = BlockLog()
    v = np.sin(np.linspace(0, 20, 1000)).astype(np.float32) * 5
    v[100:103] = 9.0   # run of 3 at +rail
    v[300:305] = 9.0   # run of 5
    v[500] = 9.0       # single sample at the rail: not a clip run
    v[600:604] = -8.5  # run of 4 at -rail
    v[700:702] = -8.5  # run of 2: too short
    for k in range(10):
        log.add(T0 + k * B * NS, RATE, k, v[k * B:(k + 1) * B])
    ch, warns = run(log)
    assert ch.count(FLAG_CLIPPED) == 3 + 5 + 4
    assert set(np.flatnonzero(ch.flags & FLAG_CLIPPED)) == (
        set(range(100, 103)) | set(range(300, 305)) | set(range(600, 604)))
    assert any("12 sample(s) clipped" in m for m, _ in warns)


def test_clip_mask_ignores_invalid_and_zero_rails():
    v = np.zeros(10, dtype=np.float32)
    assert not clip_mask(v, np.ones(10, bool)).any()  # a silent channel is not clipped
    v = np.array([1, 5, 5, 5, 2, np.nan], dtype=np.float32)
    assert clip_mask(v, np.isfinite(v)).sum() == 3


def test_duplicate_block_dropped():
    log = blocks(5)
    log.add(T0 + 2 * B * NS, RATE, 2, np.arange(200, 300, dtype=np.float32))  # resent block 2
    log.add(T0 + 5 * B * NS, RATE, 5, np.arange(500, 600, dtype=np.float32))
    ch, warns = run(log)
    assert len(ch) == 600 and not ch.flags.any()
    assert np.array_equal(ch.values, np.arange(600, dtype=np.float32))
    assert any("1 duplicate block" in m for m, _ in warns)


def test_differing_copy_of_a_block_is_refused_not_picked():
    log = blocks(5)
    log.add(T0 + 2 * B * NS, RATE, 2, np.full(B, -1.0, np.float32), source=7)  # other data
    log.add(T0 + 5 * B * NS, RATE, 5, np.arange(500, 600, dtype=np.float32))
    ch, warns = run(log)
    assert len(ch) == 600
    refused = ch.flags == FLAG_CONFLICT
    assert np.array_equal(np.flatnonzero(refused), np.arange(200, 300))
    assert np.isnan(ch.values[refused]).all()
    ok = ~refused
    assert np.array_equal(ch.values[ok], np.arange(600, dtype=np.float32)[ok])
    (msg, t), = [(m, t) for m, t in warns if "disagree" in m]
    assert "MCAP channels 0 and 7 both publish /drum/accel" in msg and "1 block(s)" in msg
    assert t == T0 + 200 * NS


def test_timestamp_glitch_repaired_from_counter():
    ch, warns = run(blocks(t_shift=lambda k: 37 * NS if k == 4 else 0))
    assert len(ch) == 1000 and not ch.flags.any()
    assert np.array_equal(ch.values, np.arange(1000, dtype=np.float32))
    assert any("repaired from the counter" in m and t == T0 + 400 * NS + 37 * NS
               for m, t in warns)


def test_timestamp_backwards_glitch_repaired():
    ch, warns = run(blocks(t_shift=lambda k: -250 * NS if k == 6 else 0))
    assert np.array_equal(ch.values, np.arange(1000, dtype=np.float32))
    assert not ch.flags.any()
    assert any("repaired" in m for m, _ in warns)


def test_lasting_forward_step_with_contiguous_counter_is_a_pause():
    # From block 5 on, the clock is 2.5 s ahead: a pause in logging.
    ch, warns = run(blocks(t_shift=lambda k: 2500 * NS if k >= 5 else 0))
    assert len(ch) == 1000 + 2500
    assert ch.count(FLAG_DROPPED) == 2500
    assert np.array_equal(ch.values[3000:], np.arange(500, 1000, dtype=np.float32))
    assert any("pause" in m for m, _ in warns)


def test_lasting_backward_step_placed_by_counter():
    ch, warns = run(blocks(t_shift=lambda k: -3000 * NS if k >= 5 else 0))
    assert len(ch) == 1000 and not ch.flags.any()
    assert np.array_equal(ch.values, np.arange(1000, dtype=np.float32))
    assert any("backwards" in m for m, _ in warns)


def test_no_counter_places_by_time():
    # proto3 leaves a missing seq at 0: placement and gaps come from time alone.
    ch, warns = run(blocks(skip=(3,), seq_of=lambda k: 0))
    assert len(ch) == 1000 and ch.count(FLAG_DROPPED) == 100
    assert set(np.flatnonzero(ch.flags)) == set(range(300, 400))


def test_bad_and_changing_rates_drop_blocks():
    rates = [RATE] * 10
    rates[2] = 0.0
    rates[4] = float("nan")
    rates[7] = 2000.0
    ch, warns = run(blocks(rates=rates))
    assert len(ch) == 1000
    assert ch.count(FLAG_DROPPED) == 300
    text = " | ".join(m for m, _ in warns)
    assert "2 block(s) with a sample rate that is not positive" in text
    assert "from 1000.0 Hz to 2000.0 Hz" in text


def test_huge_seq_jump_is_not_believed():
    ch, warns = run(blocks(seq_of=lambda k: k if k < 5 else k + 2**40))
    assert len(ch) == 1000  # placed by time, no 10^14-sample gap allocated
    assert any("not believed" in m for m, _ in warns)


def test_counter_gap_with_blocks_of_varying_length():
    log = BlockLog()
    sizes = [100, 80, 120, 100, 90]
    start = np.cumsum([0] + sizes)
    for k, n in enumerate(sizes):
        if k == 2:
            continue  # lost: its length is known only from time
        log.add(T0 + int(start[k]) * NS, RATE, k,
                np.arange(start[k], start[k] + n, dtype=np.float32))
    ch, _ = run(log)
    assert len(ch) == sum(sizes) and ch.count(FLAG_DROPPED) == 120
    ok = ch.flags == 0
    assert np.array_equal(ch.values[ok], np.flatnonzero(ok).astype(np.float32))


def test_channel_time_counts_from_recording_zero():
    built = assemble_channel("drum_accel", blocks(3), lambda m, t: None)
    assert built.origin_ns == T0
    assert built.channel(T0 - 2_500_000_000).t0_s == pytest.approx(2.5)


@pytest.mark.parametrize("shift_ns", [-10**18, -70 * NS, 3 * 10**12])
def test_glitch_in_the_first_timestamp_does_not_shift_the_channel(shift_ns):
    built = assemble_channel("drum_accel", blocks(t_shift=lambda k: shift_ns if k == 0 else 0),
                             lambda m, t: None)
    assert built.origin_ns == T0
    ch = built.channel(T0)
    assert len(ch) == 1000 and not ch.flags.any()
    assert np.array_equal(ch.values, np.arange(1000, dtype=np.float32))


def test_empty_log_and_unusable_rates():
    assert assemble_channel("drum_accel", BlockLog(), lambda m, t: None) is None
    warns = []
    log = blocks(3, rates=[0.0, -1.0, float("inf")])
    assert assemble_channel("drum_accel", log, lambda m, t: warns.append(m)) is None
    assert any("left out" in m for m in warns)


def test_blocks_out_of_file_order_are_put_back():
    src = blocks(8)
    log = BlockLog()
    for k in (0, 1, 3, 2, 4, 6, 5, 7):  # two late blocks
        log.add(src.t0_ns[k], RATE, src.seq[k], src.samples(k))
    ch, warns = run(log)
    assert np.array_equal(ch.values, np.arange(800, dtype=np.float32)) and not ch.flags.any()
    assert any("out of order" in m for m, _ in warns)


def test_counter_reset_keeps_file_order_and_places_by_time():
    # The logger restarted its counter at block 5; times run on.
    ch, warns = run(blocks(seq_of=lambda k: k if k < 5 else k - 5))
    assert np.array_equal(ch.values, np.arange(1000, dtype=np.float32)) and not ch.flags.any()
    assert any("counter going backwards" in m for m, _ in warns)


@settings(max_examples=60, deadline=None)
@given(lost=st.sets(st.integers(1, 29), max_size=12), nan=st.sets(st.integers(0, 2999),
                                                                   max_size=40))
def test_masked_counts_are_exact(lost, nan):
    """Any pattern of lost blocks and NaN samples: counts and positions exact.

    Blocks lost at the very end leave no trace: the channel ends at the last
    block received.
    """
    ch, _ = run(blocks(30, skip=lost, nan_at=nan))
    last = max(set(range(30)) - lost)
    n = (last + 1) * B
    expect_drop = {i for k in lost for i in range(k * B, (k + 1) * B) if i < n}
    expect_nan = {i for i in nan if i // B not in lost and i < n}
    assert len(ch) == n
    assert set(np.flatnonzero(ch.flags & FLAG_DROPPED)) == expect_drop
    assert set(np.flatnonzero(ch.flags & FLAG_NAN)) == expect_nan
    ok = ch.flags == 0
    assert np.array_equal(ch.values[ok], np.flatnonzero(ok).astype(np.float32))


@pytest.mark.parametrize("bad_seq", [1000, 2**40, 3])
def test_single_counter_glitch_placed_by_time(bad_seq):
    ch, warns = run(blocks(seq_of=lambda k: bad_seq if k == 5 else k))
    assert np.array_equal(ch.values, np.arange(1000, dtype=np.float32)) and not ch.flags.any()
    assert warns


@settings(max_examples=150, deadline=None)
@given(n=st.integers(2, 400), faults=st.lists(
    st.tuples(st.integers(0, 399), st.sampled_from(
        ["skip", "glitch", "step", "back", "dup", "seq", "reset", "short", "jitter",
         "jitter2", "half", "half1"])),
    max_size=12), counter=st.booleans())
@example(n=2, faults=[(0, "skip"), (1, "skip")], counter=False)  # no block left at all
def test_blocks_placed_in_step_as_one_by_one(n, faults, counter):
    # the placer takes the blocks that follow their predecessor exactly in one
    # step; on any mix of faults it must place every block where the
    # block-by-block rules do, with the same warnings
    from pipeline.io import placement, placer

    kinds = {}
    for k, kind in faults:
        kinds.setdefault(k % n, kind)
    log = BlockLog()
    shift, seq_shift = 0, 0
    for k in range(n):
        kind = kinds.get(k)
        if kind == "skip":
            continue
        size = 37 if kind == "short" else B
        shift += {"step": 5 * B * NS, "back": -3 * B * NS}.get(kind, 0)
        seq_shift += -50 if kind == "reset" else 0
        t0 = T0 + k * B * NS + shift + {"glitch": 7 * B * NS, "jitter": NS, "jitter2": 2 * NS,
                                          "half": B // 2 * NS, "half1": (B // 2 + 1) * NS,
                                          }.get(kind, 0)
        seq = (k + seq_shift + (9 if kind == "seq" else 0)) if counter else 0
        log.add(t0, RATE, seq, np.arange(k * B, k * B + size, dtype=np.float32))
        if kind == "dup":
            log.add(t0, RATE, seq, np.arange(k * B, k * B + size, dtype=np.float32))
    fast = placement.place_blocks(log, lambda m, t: None)[0]
    got_warns = []
    placement.place_blocks(log, lambda m, t: got_warns.append((m, t)))
    slow_warns = []
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(placer.Placer, "place_in_step", lambda self, j: j)
        slow = placement.place_blocks(log, lambda m, t: slow_warns.append((m, t)))[0]
    assert got_warns == slow_warns
    assert (fast is None) == (slow is None) == (len(log) == 0)  # every block skipped
    if fast is not None:
        assert list(fast.blocks) == list(slow.blocks)
        assert list(fast.index) == list(slow.index)
        assert fast.clock_steps == slow.clock_steps and fast.conflicts == slow.conflicts


def test_a_channel_without_blocks_is_left_out_with_a_warning():
    # reachable by a caller that does not check for blocks first: no placement,
    # no rate, and a warning without a time (there is no block to take one from)
    from pipeline.io import placement

    warns = []
    placed, rate = placement.place_blocks(BlockLog(), lambda m, t: warns.append((m, t)))
    assert placed is None and np.isnan(rate)
    assert warns == [("no block with a usable sample rate: channel left out", None)]

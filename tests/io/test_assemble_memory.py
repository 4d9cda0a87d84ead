"""Blocks stored in chunks and freed while the channel is filled: same channel, less memory."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from pipeline.io import assemble as A
from pipeline.io import blocklog
from pipeline.io.assemble import BlockLog, assemble_channel
from pipeline.recording import FLAG_ABSURD, FLAG_CLIPPED, FLAG_DROPPED, FLAG_NAN

T0 = 1_600_000_000_000_000_000
NS = 1_000_000  # ns per sample at 1 kHz
B = 10


@pytest.fixture(params=["default", "tiny"])
def chunking(request, monkeypatch):
    """Default chunk sizes, and chunks far smaller than a block (blocks span chunks,
    runs span scan pieces)."""
    if request.param == "tiny":
        monkeypatch.setattr(blocklog, "CHUNK_MIN", 7)
        monkeypatch.setattr(blocklog, "CHUNK_MAX", 23)
        monkeypatch.setattr(A, "SCAN_SAMPLES", 5)
    return request.param


def test_samples_come_back_as_added(chunking):
    rng = np.random.default_rng(0)
    log = BlockLog()
    added = []
    for k in range(40):
        v = rng.normal(size=int(rng.integers(0, 30))).astype(np.float32)
        added.append(v)
        if k % 3:
            log.add(T0 + k, 1000.0, k, v)
        else:  # the batched path: one block at a time through add_many
            log.add_many(np.array([T0 + k]), np.array([1000.0]), np.array([k], np.uint64),
                         np.array([v.size]), v)
    assert len(log) == 40 and log.n_samples == sum(v.size for v in added)
    for k, v in enumerate(added):
        assert np.array_equal(log.samples(k), v)
    assert np.array_equal(log.all_samples(), np.concatenate(added))
    assert list(log.start) == list(np.cumsum([0] + [v.size for v in added])[:-1])


def test_channel_from_damaged_blocks_equals_its_grid(chunking):
    """Blocks valued by their grid index: placement, gaps, NaN and clip runs exact
    wherever the chunk and piece boundaries fall."""
    n_blocks = 30
    truth = np.arange(n_blocks * B, dtype=np.float32)
    truth[[3, 57, 58, 59, 60, 61, 299]] = np.nan  # across block (and chunk) edges
    truth[[100]] = np.inf
    rail = 1000.0  # above every index: the channel's largest value
    truth[118:124] = rail  # a clip run across a block edge
    truth[200:202] = rail  # too short to be a clip run
    log = BlockLog()
    lost = {5, 6, 21}
    order = [k for k in range(n_blocks) if k not in lost]
    order[10], order[11] = order[11], order[10]  # one late block
    for k in order:
        log.add(T0 + k * B * NS, 1000.0, k, truth[k * B:(k + 1) * B])
        if k == 15:  # a duplicate of block 15
            log.add(T0 + k * B * NS, 1000.0, k, truth[k * B:(k + 1) * B])
    warns = []
    a = assemble_channel("drum_accel", log, lambda m, t: warns.append((m, t)))
    ch = a.channel(T0)
    assert len(ch) == n_blocks * B and ch.t0_s == 0.0
    dropped = np.zeros(n_blocks * B, bool)
    for k in lost:
        dropped[k * B:(k + 1) * B] = True
    nan = np.isnan(truth) & ~dropped
    absurd = np.isinf(truth) & ~dropped
    clip = np.zeros(n_blocks * B, bool)
    clip[118:124] = True
    assert np.array_equal(ch.flags & FLAG_DROPPED != 0, dropped)
    assert np.array_equal(ch.flags & FLAG_NAN != 0, nan)
    assert np.array_equal(ch.flags & FLAG_ABSURD != 0, absurd)
    assert np.array_equal(ch.flags & FLAG_CLIPPED != 0, clip)
    ok = ~dropped & ~nan & ~absurd
    assert np.array_equal(ch.values[ok], truth[ok])
    assert np.isnan(ch.values[~ok]).all()
    text = [m for m, _ in warns]
    assert any(m.startswith("20 sample(s) (0.020 s) dropped") for m in text)
    assert any(m.startswith("10 sample(s) (0.010 s) dropped") for m in text)
    assert any(m.startswith(f"{int(nan.sum())} NaN/null") for m in text)
    assert any(m.startswith("6 sample(s) clipped at the rail (1000 m/s^2)") for m in text)
    assert any("duplicate" in m for m in text) and any("out of order" in m for m in text)
    assert all(t is not None for _, t in warns)


def test_blocks_are_freed_once_placed(chunking):
    log = BlockLog()
    for k in range(20):
        log.add(T0 + k * B * NS, 1000.0, k, np.ones(B, np.float32) * k)
    assemble_channel("drum_accel", log, lambda m, t: None)
    with pytest.raises(ValueError, match="released"):
        log.samples(0)
    with pytest.raises(ValueError, match="released"):
        log.samples(19)


def test_no_usable_rate_warning_has_the_first_block_time():
    log = BlockLog()
    for k in range(3):
        log.add(T0 + 7 + k * B * NS, float("nan"), k, np.zeros(B, np.float32))
    warns = []
    assert assemble_channel("drum_accel", log, lambda m, t: warns.append((m, t))) is None
    assert ("no block with a usable sample rate: channel left out", T0 + 7) in warns


_PEAK_SCRIPT = textwrap.dedent("""
    import sys
    import numpy as np
    from pipeline.io.assemble import BlockLog, assemble_channel

    def status(key):
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key):
                    return int(line.split()[1]) * 1024

    n_blocks, b = 320_000, 100  # 32 M samples, 128 MB of float32
    log = BlockLog()
    block = np.random.default_rng(0).normal(0, 1, (1000, b)).astype(np.float32).ravel()
    for k0 in range(0, n_blocks, 1000):
        k = np.arange(k0, k0 + 1000)
        log.add_many(1_600_000_000_000_000_000 + k * b * 1_000_000, np.full(1000, 1000.0),
                     k.astype(np.uint64), np.full(1000, b), block)
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")  # restart the peak (VmHWM) from here
    before = status("VmRSS")
    a = assemble_channel("drum_accel", log, lambda m, t: None)
    print(status("VmHWM") - before, a.values.nbytes + a.flags.nbytes)
""")


@pytest.mark.skipif(not Path("/proc/self/clear_refs").exists(), reason="Linux peak RSS")
def test_assembling_does_not_hold_blocks_and_channel_at_once():
    """The peak memory added while a long channel is assembled stays well under the
    channel's own arrays (blocks freed as they are placed, no whole-channel
    temporaries); holding the blocks and the result together would add all of it."""
    out = subprocess.run([sys.executable, "-c", _PEAK_SCRIPT], capture_output=True, text=True,
                         check=True, timeout=120, cwd=Path(__file__).resolve().parents[2])
    rise, arrays = (int(x) for x in out.stdout.split())
    assert rise < 0.75 * arrays, (rise / 2**20, arrays / 2**20)

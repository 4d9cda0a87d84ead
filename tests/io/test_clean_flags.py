"""A clean channel's flags after reading: no byte per sample, the same answers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline import io
from pipeline.recording import FLAG_DROPPED, Channel


def _channel(flags: np.ndarray) -> Channel:
    return Channel("drum_accel", 0.5, 1000.0, np.arange(flags.size, dtype=np.float32), flags)


def test_a_clean_channel_holds_no_flag_bytes_and_answers_the_same():
    full = _channel(np.zeros(10_000, np.uint8))
    clean = full.compact()
    assert clean.flags.strides == (0,) and clean.flags.base.nbytes <= 1
    assert clean.flags.dtype == np.uint8 and clean.flags.shape == full.flags.shape
    np.testing.assert_array_equal(clean.valid, full.valid)
    w, w_full = clean.window(1.0, 3.2), full.window(1.0, 3.2)
    np.testing.assert_array_equal(w.flags, w_full.flags)
    np.testing.assert_array_equal(w.flags == 0, w_full.flags == 0)
    assert clean.count(FLAG_DROPPED) == 0
    with pytest.raises(ValueError):  # written into only after a copy
        clean.flags[3] = FLAG_DROPPED
    copy = clean.flags.copy()
    copy[3] = FLAG_DROPPED
    assert _channel(copy).count(FLAG_DROPPED) == 1


def test_a_flagged_channel_keeps_its_flags():
    flags = np.zeros(1000, np.uint8)
    flags[10:20] = FLAG_DROPPED
    ch = _channel(flags)
    assert ch.compact() is ch


SAMPLES = Path(__file__).resolve().parents[2] / "data_samples"


def test_reading_a_clean_log_frees_its_flags():
    rec = io.read(SAMPLES / "paper_compaction_run.mcap")
    clean = [ch for ch in rec.channels.values() if not ch.flags.any()]
    assert clean, "the sample log has a clean channel"
    assert all(ch.flags.strides == (0,) for ch in clean)

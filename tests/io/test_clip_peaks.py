"""The clip detector on sine waves: flat tops of one or two samples are found,
sample for sample, and real peaks with noise are never taken for a rail."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.io.clip import MIN_RAIL_PEAKS, RANGE_SCALING, clip_mask, find_clipping
from pipeline.io.limits import RANGE_MARGIN

RATE_HZ = 1000.0
F_HZ = 40.3  # not a whole number of samples a cycle: the sample phase wanders
AMP = 50.0


def _sine(seconds: float = 5.0, noise: float = 0.1, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * RATE_HZ)) / RATE_HZ
    return AMP * np.sin(2 * np.pi * F_HZ * t) + noise * rng.standard_normal(t.size)


def _flat_top_lengths(truth: np.ndarray) -> np.ndarray:
    d = np.diff(np.r_[0, truth.astype(np.int8), 0])
    return np.flatnonzero(d == -1) - np.flatnonzero(d == 1)


@pytest.mark.parametrize("depth, longest", [(0.003, 1), (0.02, 2)])
def test_flat_tops_of_one_or_two_samples_are_found_sample_for_sample(depth, longest):
    """A range ``depth`` below the peak: each cycle clips one (or two) samples."""
    x = _sine()
    rail = float(np.float32((1.0 - depth) * AMP))
    truth = np.abs(x) >= rail
    clipped = np.clip(x, -rail, rail).astype(np.float32)
    tops = _flat_top_lengths(truth)
    print(f"\nrail {rail:.3f} m/s^2 ({100 * depth:.1f} % below the peak): {tops.size} flat "
          f"tops of {tops.min()} to {tops.max()} samples, {truth.sum()} samples at the rail")
    assert tops.max() == longest  # the case the old 3-sample rule missed
    found = clip_mask(clipped, np.ones(x.size, bool))
    assert np.array_equal(found, truth)
    mask, rails = find_clipping(clipped, np.ones(x.size, bool))
    assert np.array_equal(mask, truth)
    assert rails == (-rail, rail)


@pytest.mark.parametrize("seed", range(20))
def test_real_peaks_with_noise_are_no_rail(seed):
    """Unclipped sines with sensor noise (float32, and quantized as a 16-bit
    converter on +-500 m/s^2 would): no sample taken for clipped."""
    x = _sine(seconds=30.0, noise=0.05, seed=seed)
    ok = np.ones(x.size, bool)
    assert not clip_mask(x.astype(np.float32), ok).any()
    q = 1000.0 / 2**16
    quantized = (np.round(x / q) * q).astype(np.float32)
    top = quantized == quantized.max()
    print(f"\nseed {seed}: the top converter step holds {top.sum()} sample(s)")
    assert not clip_mask(quantized, ok).any()
    assert not find_clipping(quantized, ok)[0].any()


def test_a_rail_met_at_fewer_peaks_than_the_rule_is_no_rail():
    """A handful of equal maxima (a short stretch at one converter step) is not
    enough: the rule needs ``MIN_RAIL_PEAKS`` separate cycle peaks."""
    x = _sine(seconds=(MIN_RAIL_PEAKS - 8) / F_HZ, noise=0.0)
    rail = 0.997 * AMP
    clipped = np.clip(x, -np.inf, rail).astype(np.float32)
    assert not clip_mask(clipped, np.ones(x.size, bool)).any()


def test_the_declared_range_clips_however_few_samples_reach_it():
    """With ``drum_range_mps2`` declared, every sample at the range (within the
    logger's scaling) is clipped, even a single peak."""
    x = _sine(seconds=0.1, noise=0.0)  # four cycles: too few for the recurrence rule
    rng = 0.995 * AMP
    clipped = np.clip(x, -rng, rng).astype(np.float32)
    mask, rails = find_clipping(clipped, np.ones(x.size, bool), range_mps2=rng)
    at_rail = np.abs(x) >= rng
    assert at_rail.sum() >= 4 and not (at_rail & ~mask).any()
    # within the logger's scaling of the range a reading is no measurement either
    assert np.array_equal(mask, np.abs(clipped) >= rng / RANGE_SCALING)
    assert rails[-1] == pytest.approx(rng, rel=1e-6)
    # well below the range nothing is clipped
    assert not find_clipping(clipped, np.ones(x.size, bool), range_mps2=2 * AMP)[0].any()
    assert RANGE_SCALING == RANGE_MARGIN  # the same scaling allowance as the limits


def test_invalid_samples_at_the_rail_do_not_count():
    x = _sine(noise=0.05)
    rail = float(np.float32(0.997 * AMP))
    clipped = np.clip(x, -np.inf, rail).astype(np.float32)
    valid = clipped < rail  # every sample at the rail already invalid
    assert not clip_mask(clipped, valid).any()

"""What the lift-off indicator cannot judge: orders folded onto or unresolved
at the logger's rate, and frames whose kernel holds clipped samples."""

from __future__ import annotations

import numpy as np

from pipeline.recording import FLAG_CLIPPED, Channel
from pipeline.results.tracking import ORDERS
from pipeline.spectral.indicators import (
    MAX_CLIPPED_WEIGHT,
    clean_orders,
    clipped_frames,
    resolution_note,
)
from pipeline.tracking.orders import NOISE_ORDERS, below_nyquist, folded_onto, order_sigma_s

EVERY = tuple(ORDERS) + NOISE_ORDERS


def _w(f_hz: float) -> np.ndarray:
    return np.array([2 * np.pi * f_hz])


def test_at_200_hz_a_40_hz_harmonic_3_folds_onto_order_2():
    """120 Hz sampled at 200 Hz reads as 80 Hz; 160 and 240 Hz as 40 Hz."""
    fold = dict(zip(EVERY, folded_onto(EVERY, _w(40.0), 200.0)[0], strict=True))
    res = dict(zip(EVERY, below_nyquist(EVERY, _w(40.0), 200.0)[0], strict=True))
    assert fold[2.0] and fold[1.0] and not fold[0.5] and not fold[1.5]
    assert not res[2.5] and not res[3.0]
    note = resolution_note(200.0, 2 * np.pi * 40.0, "drum_accel", EVERY)
    print("\n" + note)
    assert "order 2 (80.0 Hz) folded onto by harmonic(s) 3 (120.0 Hz)" in note
    assert "2.5 (100.0 Hz) and 3 (120.0 Hz) not resolved" in note


def test_a_fast_logger_has_every_order_clean():
    """1 kHz at 42 Hz: harmonic 8 at 336 Hz is below Nyquist, nothing folds."""
    assert clean_orders(EVERY, _w(42.0), 1000.0).all()
    assert resolution_note(1000.0, 2 * np.pi * 42.0, "drum_accel", EVERY) == ""


def test_folding_is_judged_against_the_order_filter_stop_band():
    """At 42 Hz and 200 Hz harmonic 3 (126 Hz) lands at 74 Hz: 0.5 Hz from order
    1.75 (a noise order), 10 Hz from order 2 (outside the 5 Hz stop band)."""
    fold = dict(zip(EVERY, folded_onto(EVERY, _w(42.0), 200.0)[0], strict=True))
    assert fold[1.75] and not fold[2.0]


def test_frames_near_clipped_samples_are_not_judged():
    rate = 1000.0
    n = 10_000
    flags = np.zeros(n, np.uint8)
    flags[5000] = FLAG_CLIPPED  # one sample at the rail at t = 5 s
    ch = Channel("drum_accel", 0.0, rate, np.zeros(n, np.float32), flags)
    t = np.arange(0.5, 9.5, 0.01)
    out = clipped_frames(ch, t)
    sigma = order_sigma_s()
    # the kernel weight of one sample at distance d, against the limit
    d = np.abs(t - 5.0)
    weight = np.exp(-0.5 * (d / sigma) ** 2) / (sigma * rate * np.sqrt(2 * np.pi))
    # the same frames, up to the rounding of a frame to its nearest sample
    assert np.count_nonzero(out != (weight > MAX_CLIPPED_WEIGHT)) <= 2
    print(f"\none clipped sample leaves {out.sum() * 0.01:.2f} s of frames unjudged")
    assert out[np.argmin(d)] and not out[d > 0.5].any()
    assert not clipped_frames(Channel("drum_accel", 0.0, rate, np.zeros(n, np.float32),
                                      np.zeros(n, np.uint8)), t).any()

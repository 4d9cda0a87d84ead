"""The fit's envelope operator: the sparse frame operator against the
convolution, and both against an analytic envelope."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.fit.envelope import SIGMA_S, FrameEnvelope, envelope, envelope_once, order_phasors

FS_HZ = 1000.0


def _span(n: int = 5000):
    t = np.arange(n) / FS_HZ
    theta = 90.0 * t + 20.0 * t**2  # a sweep from 90 rad/s up
    return t, theta


def test_frame_operator_equals_the_convolution_with_gaps_and_edges():
    t, theta = _span()
    rng = np.random.default_rng(2)
    x = (1.0 + 0.4 * t) * np.sin(theta + 0.3) + 0.8 + 0.05 * rng.standard_normal(t.size)
    valid = np.ones(t.size, bool)
    valid[1800:1950] = False
    valid[3333] = False
    x[~valid] = np.nan
    frames = np.r_[np.arange(0, t.size, 20), t.size - 1]  # the edges included
    op = FrameEnvelope(valid, FS_HZ, theta, frames)
    x0 = np.where(valid, x - np.mean(x[valid]), 0.0)
    ref = envelope(x0, valid, 0.0, FS_HZ, theta, frames)
    got = op.complex(x)
    assert np.array_equal(np.isnan(got), np.isnan(ref))
    assert np.nanmax(np.abs(got - ref)) < 1e-12
    np.testing.assert_allclose(op.magnitude(x), np.abs(ref), rtol=0, atol=1e-12)


def test_frame_operator_reads_a_known_amplitude_and_phase():
    """``a = A sin(theta + phi)`` plus a bias: ``A exp(i phi)`` inside the span,
    the modulation of A through the Gaussian's gain."""
    t, theta = _span(8000)
    f_m, depth = 0.5, 0.2
    amp = 3.0 * (1.0 + depth * np.cos(2 * np.pi * f_m * t))
    x = amp * np.sin(theta - 0.7) + 2.5
    frames = np.arange(500, 7500, 20)
    got = FrameEnvelope(np.ones(t.size, bool), FS_HZ, theta, frames).complex(x)
    gain = np.exp(-2 * np.pi**2 * SIGMA_S**2 * f_m**2)
    truth = 3.0 * (1.0 + depth * gain * np.cos(2 * np.pi * f_m * t[frames])) * np.exp(-0.7j)
    # the bias is removed as the span's mean, which the tone's own mean leaves
    # at a few 1e-4 of it; the image at 2 theta is below 1e-4 here
    assert np.max(np.abs(got - truth)) < 1e-3 * 3.0


def test_frames_without_valid_samples_are_nan():
    t, theta = _span(2000)
    valid = np.ones(t.size, bool)
    valid[800:1300] = False
    op = FrameEnvelope(valid, FS_HZ, theta, np.array([100, 1050, 1900]))
    out = op.complex(np.where(valid, np.sin(theta), np.nan))
    assert np.isnan(out[1]) and np.all(np.isfinite(out[[0, 2]]))
    assert abs(out[0]) == pytest.approx(1.0, abs=0.05)


def test_orders_demodulated_together_equal_one_at_a_time():
    # equally spaced orders share two exponentials (products for the rest);
    # the result must be each order's own envelope, and a known line's amplitude
    t, theta = _span(30000)
    rng = np.random.default_rng(5)
    x = 2.0 * np.sin(1.25 * theta + 0.4) + 0.1 * rng.standard_normal(t.size)
    valid = np.ones(t.size, bool)
    valid[9000:9400] = False
    frames = np.arange(1000, 29000, 50)
    orders = np.array([0.75, 1.25, 1.75, 2.25, 2.75])
    together = envelope_once(x, valid, FS_HZ, theta, frames, 0.2, orders=orders)
    for j, k in enumerate(orders):
        alone = envelope_once(x, valid, FS_HZ, k * theta, frames, 0.2)
        np.testing.assert_allclose(together[j], alone, rtol=1e-11, atol=1e-12)
    ok = np.isfinite(together[1])
    assert np.median(np.abs(np.abs(together[1][ok]) - 2.0)) < 0.01
    # unequal spacing takes one exponential per order
    odd = np.array([0.75, 1.3, 2.0])
    np.testing.assert_array_equal(order_phasors(theta, odd),
                                  np.exp(-1j * odd[:, None] * theta[None, :]))


def test_envelope_once_equals_the_convolution_with_gaps_and_edges():
    """The direct sums at the frames are the normalized convolution of
    :func:`envelope`, at the span's edges and across a gap alike."""
    t, theta = _span(12000)
    rng = np.random.default_rng(11)
    x = (1.0 + 0.2 * t) * np.sin(theta + 0.3) + 0.4 + 0.05 * rng.standard_normal(t.size)
    valid = np.ones(t.size, bool)
    valid[4000:4600] = False
    x[~valid] = np.nan
    frames = np.r_[0, 3, np.arange(100, t.size - 100, 50), 4300, t.size - 1]
    x0 = np.where(valid, x - np.mean(x[valid]), 0.0)
    ref = envelope(x0, valid, 0.0, FS_HZ, theta, frames, sigma_s=0.15)
    got = envelope_once(x, valid, FS_HZ, theta, frames, 0.15)
    assert np.array_equal(np.isnan(got), np.isnan(ref))
    assert np.nanmax(np.abs(got - ref)) < 1e-12

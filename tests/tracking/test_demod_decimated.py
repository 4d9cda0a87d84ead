"""The frame-rate cascade of the order demodulator against analytic envelopes.

A tone ``a(t) = A(t) sin(k theta + phi)`` has the order amplitude
``A(t) exp(i phi)``; through the Gaussian low-pass a modulation
``A(t) = 1 + m sin(2 pi f_m t)`` keeps its depth times ``G(f_m) =
exp(-2 pi^2 sigma^2 f_m^2)``. These are the ground truths; the single-kernel
demodulator is compared as a second, independent implementation.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.recording import Channel
from pipeline.tracking.demod import (
    decimation_factor,
    demodulate,
    demodulate_decimated,
)
from pipeline.tracking.orders import order_sigma_s

FS_HZ = 1000.0
FRAME_HZ = 100.0
SIGMA_S = order_sigma_s()  # the order tracks' kernel, 0.118 s


def _sweep(duration_s: float = 20.0, omega0: float = 150.0, rate: float = 5.0):
    t = np.arange(int(duration_s * FS_HZ)) / FS_HZ
    omega = omega0 + rate * t
    theta = omega0 * t + 0.5 * rate * t**2
    return t, omega, theta


def _channel(values: np.ndarray, flags: np.ndarray | None = None) -> Channel:
    flags = np.zeros(values.size, np.uint8) if flags is None else flags
    return Channel("drum_accel", 0.0, FS_HZ, values, flags)


def _frames(t0: float, t1: float) -> np.ndarray:
    return t0 + np.arange(int((t1 - t0) * FRAME_HZ)) / FRAME_HZ


def _phase(t, theta):
    return lambda tq: np.interp(tq, t, theta)


def test_modulated_orders_match_the_analytic_envelope():
    t, _, theta = _sweep()
    f_m, depth = 0.4, 0.3
    a1 = 2.0 * (1.0 + depth * np.sin(2 * np.pi * f_m * t))
    x = a1 * np.sin(theta + 0.4) + 0.5 * np.sin(2.0 * theta - 1.0) + 0.2 * np.sin(0.5 * theta)
    frames = _frames(2.0, 18.0)
    dem = demodulate_decimated(_channel(x), _phase(t, theta), (0.0, t[-1]), (0.5, 1.0, 2.0),
                               SIGMA_S, frames)
    amp = 2j * dem.z
    gain = np.exp(-2 * np.pi**2 * SIGMA_S**2 * f_m**2)
    truth1 = 2.0 * (1.0 + depth * gain * np.sin(2 * np.pi * f_m * frames)) * np.exp(0.4j)
    assert np.max(np.abs(amp[:, 1] - truth1)) / 2.0 < 2e-4
    assert np.max(np.abs(amp[:, 2] - 0.5 * np.exp(-1.0j))) < 2e-4
    assert np.max(np.abs(amp[:, 0] - 0.2)) < 2e-4
    assert np.all(dem.support == pytest.approx(1.0, abs=1e-9))


def test_half_order_neighbour_is_rejected_as_designed_at_the_lowest_speed():
    """At 10 Hz excitation the order-1.5 tone sits 5 Hz from order 1, where the
    kernel was sized for a 1e-3 response."""
    t = np.arange(20000) / FS_HZ
    theta = 2 * np.pi * 10.0 * t
    x = np.sin(1.5 * theta)
    dem = demodulate_decimated(_channel(x), _phase(t, theta), (0.0, t[-1]), (1.0,), SIGMA_S,
                               _frames(3.0, 17.0))
    leak = np.abs(2 * dem.z[:, 0])
    assert np.max(leak) == pytest.approx(1e-3, rel=0.02)


def test_a_tone_at_the_frame_rate_from_the_order_does_not_alias():
    """After mixing, a tone 100 Hz from the order sits at the frame rate: without
    the full-rate first stage it would fold onto the order itself."""
    t, omega, theta = _sweep()
    x = np.sin(theta) + np.sin(theta + 2 * np.pi * FRAME_HZ * t)
    dem = demodulate_decimated(_channel(x), _phase(t, theta), (0.0, t[-1]), (1.0,), SIGMA_S,
                               _frames(2.0, 18.0))
    assert np.max(np.abs(2j * dem.z[:, 0] - 1.0)) < 1e-6


def test_gap_and_edges_agree_with_the_single_kernel_demodulator():
    t, _, theta = _sweep()
    x = (1.0 + 0.1 * t) * np.sin(theta) + 0.3 * np.sin(1.5 * theta + 0.2)
    x = x + 0.05 * np.random.default_rng(4).standard_normal(t.size)
    flags = np.zeros(t.size, np.uint8)
    flags[7000:7300] = 1  # a dropped block
    x[7000:7300] = np.nan
    frames = _frames(0.5, 19.5)  # reaches into both ends of the log
    ch = _channel(x, flags)
    orders = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
    a = demodulate(ch, _phase(t, theta), (0.0, t[-1]), orders, SIGMA_S, frames)
    b = demodulate_decimated(ch, _phase(t, theta), (0.0, t[-1]), orders, SIGMA_S, frames)
    assert b.dz_dt is None
    # the two kernels differ only in their truncation (single kernel at 4 sigma)
    assert np.max(np.abs(a.support - b.support)) < 1e-4
    sure = (a.support > 0.5) & (b.support > 0.5)
    assert np.array_equal(np.isnan(a.z[sure]), np.isnan(b.z[sure]))
    assert np.nanmax(np.abs(a.z[sure] - b.z[sure])) < 2e-3 * np.nanmax(np.abs(a.z[:, 1]))
    # the gap pulls the support down in the same frames
    assert np.array_equal(a.support > 0.95, b.support > 0.95)


def test_frames_off_the_sample_grid_fall_back_to_the_single_kernel():
    t, _, theta = _sweep(5.0)
    x = np.sin(theta)
    frames = 1.0 + np.cumsum(np.r_[0.0, np.full(199, 0.0101)])  # 10.1 samples apart
    ch = _channel(x)
    idx = np.rint(frames * FS_HZ).astype(int)
    assert decimation_factor(FS_HZ, SIGMA_S, idx) == 1
    a = demodulate(ch, _phase(t, theta), (0.0, t[-1]), (1.0,), SIGMA_S, frames)
    b = demodulate_decimated(ch, _phase(t, theta), (0.0, t[-1]), (1.0,), SIGMA_S, frames)
    np.testing.assert_array_equal(a.z, b.z)


def test_decimation_needs_a_kernel_wide_against_the_frames():
    idx = np.arange(0, 1000, 10)
    assert decimation_factor(1000.0, 0.118, idx) == 10
    assert decimation_factor(1000.0, 0.03, idx) == 1  # 3 frames per sigma: too narrow
    assert decimation_factor(200.0, 0.118, np.arange(0, 400, 2)) == 2
    assert decimation_factor(1000.0, 0.118, np.arange(0, 100)) == 1  # frame = sample


def test_no_frames_and_no_samples():
    t, _, theta = _sweep(2.0)
    ch = _channel(np.sin(theta))
    empty = demodulate_decimated(ch, _phase(t, theta), (0.0, t[-1]), (1.0, 2.0), SIGMA_S,
                                 np.array([]))
    assert empty.z.shape == (0, 2) and empty.support.size == 0
    far = demodulate_decimated(ch, _phase(t, theta), (0.0, t[-1]), (1.0,), SIGMA_S,
                               _frames(50.0, 51.0))
    assert np.all(np.isnan(far.z)) and np.all(far.support == 0)

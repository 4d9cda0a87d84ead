"""The tracker's batch form against step-by-step filterpy, and the demodulator's
frame-only convolutions against full-rate ones: equal to rounding."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.signal import oaconvolve

from pipeline.tracking import demod
from pipeline.tracking.demod import OrderMixer, _mix_into, _stage1, _stage1_width, filter_at
from pipeline.tracking.kalman import (
    _lapack_inverse,
    rts_smooth,
    stacked_measurements,
    transition,
)


def test_padded_rows_carry_no_information():
    """Steps of 0, 1 and 3 rows stacked to one size (inverted through the
    tracker's LAPACK hook) give the updates of the unpadded rows, step by step."""
    rng = np.random.default_rng(3)
    counts = [1, 0, 3, 2, 1, 3, 0, 1]
    step = np.repeat(np.arange(len(counts)), counts)
    delta = rng.uniform(-0.02, 0.02, step.size)
    H = np.stack([np.zeros_like(delta), np.ones_like(delta), -delta], axis=1)
    z = 100.0 + rng.standard_normal(step.size)
    var = rng.uniform(0.01, 1.0, step.size)
    zs, Hs, Rs = stacked_measurements(len(counts), (step, H, z, var))
    F, Q = transition(0.04)
    batch, single = KalmanFilter(3, Hs.shape[1]), KalmanFilter(3, 1)
    for kf in (batch, single):
        kf.x, kf.P = np.array([[0.0], [100.0], [0.0]]), np.diag([1e-12, 2500.0, 4e4])
    batch.inv = _lapack_inverse(Hs.shape[1])
    xs, _, _, _ = batch.batch_filter(zs, Fs=[F] * len(counts), Qs=[2e4 * Q] * len(counts),
                                     Hs=Hs, Rs=Rs)
    for m in range(len(counts)):
        single.predict(F=F, Q=2e4 * Q)
        sel = step == m
        if sel.any():
            single.update(z[sel][:, None], R=np.diag(var[sel]), H=H[sel])
        np.testing.assert_allclose(xs[m], single.x, rtol=1e-13, atol=1e-11)
    assert zs[1] is None and zs[6] is None


def test_array_smoother_is_filterpys_rts_smoother():
    """Over a forward pass with steps of two lengths and steps without
    measurements, the smoother on the forward pass's arrays gives filterpy's
    ``rts_smoother`` (means and covariances), and differs from the filter."""
    rng = np.random.default_rng(11)
    n = 60
    h = np.where(rng.uniform(size=n) < 0.3, 0.1, 0.04)
    Fs = [np.eye(3)] + [transition(dt)[0] for dt in h[1:]]
    Qs = [np.zeros((3, 3))] + [2e4 * transition(dt)[1] for dt in h[1:]]
    step = np.repeat(np.arange(n), rng.integers(0, 3, n))
    delta = rng.uniform(-0.02, 0.02, step.size)
    H = np.stack([np.zeros_like(delta), np.ones_like(delta), -delta], axis=1)
    omega = 100.0 + 5.0 * np.sin(0.1 * step) + 0.1 * rng.standard_normal(step.size)
    zs, Hs, Rs = stacked_measurements(n, (step, H, omega, np.full(step.size, 0.01)))
    kf = KalmanFilter(3, Hs.shape[1])
    kf.x, kf.P = np.array([[0.0], [100.0], [0.0]]), np.diag([1e-12, 2500.0, 4e4])
    xs, ps, _, pps = kf.batch_filter(zs, Fs=Fs, Qs=Qs, Hs=Hs, Rs=Rs)
    want_x, want_p, _, _ = kf.rts_smoother(xs, ps, Fs=Fs, Qs=Qs)
    got_x, got_p = rts_smooth(xs, ps, pps, Fs)
    np.testing.assert_allclose(got_x, want_x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got_p, want_p, rtol=1e-12, atol=1e-15)
    assert np.abs(got_x - xs)[:-1, 1].max() > 1e-3  # it did smooth
    np.testing.assert_array_equal(got_x[-1], xs[-1])


def test_filter_inverse_is_numpys_and_refuses_a_singular_matrix():
    rng = np.random.default_rng(13)
    inverse = _lapack_inverse(3)
    for scale in (1e-8, 1.0, 1e6):
        a = rng.standard_normal((3, 3))
        s = scale * (a @ a.T + np.eye(3))
        np.testing.assert_allclose(inverse(s), np.linalg.inv(s), rtol=1e-12, atol=0)
    with pytest.raises(np.linalg.LinAlgError):
        inverse(np.ones((3, 3)))


def test_frame_only_convolution_matches_full_rate():
    rng = np.random.default_rng(5)
    rows = rng.standard_normal((2, 3000)) + 1j * rng.standard_normal((2, 3000))
    g = np.exp(-0.5 * (np.arange(-120, 121) / 30.0) ** 2)
    dg = -np.arange(-120, 121) * g  # odd: the convolution reverses it
    idx = np.arange(-40, 3100, 10)  # reaches beyond both ends
    for kernel in (g, dg):
        full = oaconvolve(rows, kernel[None, :], mode="same", axes=1)
        inside = (idx >= 0) & (idx < rows.shape[1])
        got = filter_at(rows, kernel, idx)
        np.testing.assert_allclose(got[:, inside], full[:, idx[inside]], rtol=0, atol=1e-10)


@pytest.mark.parametrize("chunk", [16384, 7])
@pytest.mark.parametrize("dtype", [float, complex])
def test_polyphase_stage_is_the_strided_correlation(chunk, dtype, monkeypatch):
    """In one product and in chunks of outputs (as on a long pass), on real
    rows (the order demodulator's) and complex ones (the single-kernel one's)."""
    monkeypatch.setattr(demod, "_STAGE1_CHUNK", chunk)
    rng = np.random.default_rng(7)
    g = rng.uniform(size=23)
    step, n_out = 4, 50
    x = np.zeros((2, _stage1_width(g.size, step, n_out)), dtype)
    x[:, :180] = rng.standard_normal((2, 180))
    if dtype is complex:
        x[:, :180] += 1j * rng.standard_normal((2, 180))
    want = [[np.dot(g, row[m * step:m * step + g.size]) for m in range(n_out)] for row in x]
    got = _stage1(x, g, step, n_out)
    assert got.dtype == x.dtype
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)


class _CountingPhase:
    """A phase that counts the samples it is evaluated at."""

    def __init__(self) -> None:
        self.samples = 0

    def __call__(self, t):
        self.samples += np.size(t)
        return 2.0 * np.pi * 30.0 * t + 0.3 * np.sin(t)


@pytest.mark.parametrize("orders", [(0.5, 1.0, 2.0, 3.0), (0.7, 1.3)])
def test_mixing_into_parts_is_the_complex_product(orders):
    """Real and imaginary rows are the parts of ``values exp(-i k theta)``,
    through the powers of one exponential (quarter orders) or directly."""
    rng = np.random.default_rng(2)
    values = rng.standard_normal(500)
    theta = _CountingPhase()
    re, im = np.empty((len(orders), 500)), np.empty((len(orders), 500))
    _mix_into(re, im, values, OrderMixer(theta), 10.0, 1000.0, orders)
    t = 10.0 + np.arange(500) / 1000.0
    want = values * np.exp(-1j * np.asarray(orders)[:, None] * theta(t))
    np.testing.assert_allclose(re + 1j * im, want, rtol=0, atol=1e-10)


def test_mixer_keeps_the_orders_announced_for_later():
    """The orders announced with ``also`` come from the first call's chain of
    products: the phase is evaluated once for both sets, and each power is
    the one a mixer without them gives."""
    theta, plain = _CountingPhase(), OrderMixer(_CountingPhase())
    mixer = OrderMixer(theta, also=(1.25, 1.75))
    first = mixer.powers(0.0, 1000.0, 400, [2, 4, 8])
    later = mixer.powers(0.0, 1000.0, 400, [5, 7])
    assert theta.samples == 400
    for m, p in [*first.items(), *later.items()]:
        np.testing.assert_array_equal(p, plain.powers(0.0, 1000.0, 400, [m])[m])
    mixer.powers(0.5, 1000.0, 400, [5])  # another grid: evaluated afresh
    assert theta.samples == 800

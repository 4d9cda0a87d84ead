"""The compiled loops against the library calls they replace: the same numbers,
bit for bit where the arithmetic is the same, and the convolution they sum."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
import scipy.sparse

from pipeline.kernels import banded_rows_product, drum_recursion, kernel_at


def _stable_filter(rng):
    """A third-order complex filter with poles inside the unit circle, as the
    drum's three modes give."""
    poles = 0.999 * np.exp(1j * rng.uniform(0.01, 0.5, 3)) * rng.uniform(0.95, 1.0, 3)
    a = np.poly(poles).astype(complex)
    b = rng.standard_normal(4) + 1j * rng.standard_normal(4)
    zi = rng.standard_normal(3) + 1j * rng.standard_normal(3)
    return b, a, zi


@pytest.mark.parametrize("every", [1, 3, 7])
def test_drum_recursion_is_lfilter_bit_for_bit(every):
    rng = np.random.default_rng(every)
    for n in (1, 2, 5, 4001):
        b, a, zi = _stable_filter(rng)
        held = rng.standard_normal(n) * 1e4
        force = rng.standard_normal(n) * 1e4
        direct = 1.0 / 4700.0
        y = scipy.signal.lfilter(b, a, held, zi=zi)[0]
        want = force[::every] * direct - y.real[::every]
        got = drum_recursion(b, a, held, zi, force, direct, every)
        np.testing.assert_array_equal(got, want)


def test_drum_recursion_carries_nan_as_lfilter_does():
    rng = np.random.default_rng(9)
    b, a, zi = _stable_filter(rng)
    held = rng.standard_normal(50)
    held[20] = np.nan
    got = drum_recursion(b, a, held, zi, held, 0.0, 1)
    assert np.all(np.isfinite(got[:20])) and np.all(np.isnan(got[20:]))


def test_banded_rows_product_is_the_csr_product_bit_for_bit():
    rng = np.random.default_rng(4)
    n, width = 3000, 241
    # rows reaching past both ends of x (the fit's zero padding)
    first = np.r_[-120, -3, np.sort(rng.integers(0, n - width, 60)), n - width, n - 100]
    weights = rng.standard_normal((first.size, width)) + 1j * rng.standard_normal(
        (first.size, width))
    x = rng.standard_normal(n)
    pad = width
    cols = (first + pad)[:, None] + np.arange(width)[None, :]
    op = scipy.sparse.csr_matrix(
        (weights.ravel(), cols.ravel(), np.arange(first.size + 1) * width),
        shape=(first.size, n + 2 * pad))
    x_pad = np.zeros(n + 2 * pad)
    x_pad[pad:pad + n] = x
    # the padding's entries are zero in the fit's operator
    inside = (cols >= pad) & (cols < pad + n)
    op.data[~inside.ravel()] = 0.0
    weights = np.where(inside, weights, 0.0)
    np.testing.assert_array_equal(banded_rows_product(weights, first, x), op @ x_pad)


@pytest.mark.parametrize("kind", [float, complex])
def test_kernel_at_is_the_same_mode_convolution(kind):
    rng = np.random.default_rng(7)
    n = 5000
    kernel = np.exp(-0.5 * (np.arange(-300, 301) / 80.0) ** 2)
    rows = rng.standard_normal((3, n)).astype(kind)
    if kind is complex:
        rows = rows + 1j * rng.standard_normal((3, n))
    centers = np.r_[0, 5, np.arange(290, n - 290, 37), n - 7, n - 1]
    got = kernel_at(kernel, np.ascontiguousarray(rows), centers)
    for r in range(3):
        full = np.convolve(rows[r], kernel, mode="same")
        np.testing.assert_allclose(got[r], full[centers], rtol=0, atol=1e-12)

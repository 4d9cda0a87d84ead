"""Compiled inner loops of the ``k1`` fit (numba), numpy arrays in and out.

A fit runs about a hundred simulations of the drum per pass. Two loops in
each were library calls whose per-sample cost was mostly generic dispatch:
the modal recursion (``scipy.signal.lfilter`` on complex coefficients) and
the frame envelope (a complex CSR product over a real signal, which scipy
first copies to complex). Both are written here as the same arithmetic in
the same order, so they give the same numbers, bit for bit (the tests check
it against the library calls), in about a third of the time.

The functions are compiled for their one signature when this module is
imported, from numba's cache beside it after the first time; the import is
on the fit's path only, never on the reader's.
"""

from __future__ import annotations

import numba
import numpy as np

_SIG_RECURSION = numba.float64[:](numba.complex128[::1], numba.complex128[::1],
                                  numba.float64[::1], numba.complex128[::1],
                                  numba.float64[:], numba.float64, numba.int64)
_SIG_BANDED = numba.complex128[:](numba.complex128[:, ::1], numba.int64[::1],
                                  numba.float64[::1])


@numba.njit(_SIG_RECURSION, cache=True, nogil=True)
def drum_recursion(b, a, held, zi, force, direct, every):  # pragma: no cover - compiled
    """``force[::every] * direct - Re(lfilter(b, a, held, zi))[::every]``.

    The third-order filter in scipy's transposed direct form II (``a[0] == 1``),
    on a real input: the complex products with a zero imaginary part are
    written as their two real products, which is what they equal.

    Parameters
    ----------
    b, a : ndarray (4,), complex
        Numerator and denominator (``a[0] == 1``).
    held : ndarray (n,)
        The held drum force (N).
    zi : ndarray (3,), complex
        The filter's initial state.
    force : ndarray (n,)
        The drum force (N) for the direct term.
    direct : float
        The force's direct term in the drum acceleration (1/kg).
    every : int
        Keep every ``every``-th sample.

    Returns
    -------
    ndarray (ceil(n / every),)
        The drum acceleration (m/s^2).
    """
    n = held.size
    out = np.empty((n + every - 1) // every)
    b0r, b0i, b1r, b1i = b[0].real, b[0].imag, b[1].real, b[1].imag
    b2r, b2i, b3r, b3i = b[2].real, b[2].imag, b[3].real, b[3].imag
    a1, a2, a3 = a[1], a[2], a[3]
    z0, z1, z2 = zi[0], zi[1], zi[2]
    j = 0
    for i in range(n):
        x = held[i]
        y = z0 + complex(b0r * x, b0i * x)
        z0 = z1 + complex(b1r * x, b1i * x) - a1 * y
        z1 = z2 + complex(b2r * x, b2i * x) - a2 * y
        z2 = complex(b3r * x, b3i * x) - a3 * y
        if i % every == 0:
            out[j] = force[i] * direct - y.real
            j += 1
    return out


@numba.njit(_SIG_BANDED, cache=True, nogil=True)
def banded_rows_product(weights, first, x):  # pragma: no cover - compiled
    """``out[f] = sum_k weights[f, k] x[first[f] + k]`` over the ``k`` inside ``x``.

    The product of a matrix whose rows are each one band of ``weights.shape[1]``
    entries with a real vector, summed in order as scipy's CSR product does
    (entries outside ``x`` are the zero padding, which adds nothing).

    Parameters
    ----------
    weights : ndarray (rows, width), complex
    first : ndarray (rows,), int64
        Index into ``x`` of each row's first entry (may lie before 0).
    x : ndarray (n,)

    Returns
    -------
    ndarray (rows,), complex
    """
    rows, width = weights.shape
    n = x.size
    out = np.empty(rows, np.complex128)
    for f in range(rows):
        s = first[f]
        k0 = max(0, -s)
        k1 = min(width, n - s)
        sr = 0.0
        si = 0.0
        for k in range(k0, k1):
            w = weights[f, k]
            v = x[s + k]
            sr += w.real * v
            si += w.imag * v
        out[f] = complex(sr, si)
    return out


_SIG_AT = [numba.complex128[:, ::1](numba.float64[::1], numba.complex128[:, ::1],
                                    numba.int64[::1]),
           numba.float64[:, ::1](numba.float64[::1], numba.float64[:, ::1], numba.int64[::1])]


@numba.njit(_SIG_AT, cache=True, nogil=True)
def kernel_at(kernel, rows, centers):  # pragma: no cover - compiled
    """Each row correlated with the centred, odd-length ``kernel`` at the
    samples ``centers`` alone, zero beyond the row.

    ``out[r, f] = sum_j kernel[j] rows[r, centers[f] - half + j]``, ``half =
    len(kernel) // 2``: the ``mode="same"`` convolution with a symmetric
    kernel, summed directly where a few hundred frames of a long row are
    wanted (an FFT would compute every sample).

    Parameters
    ----------
    kernel : ndarray (m,)
    rows : ndarray (k, n), float or complex
    centers : ndarray (frames,), int64

    Returns
    -------
    ndarray (k, frames), of the rows' type
    """
    k_rows, n = rows.shape
    m = kernel.size
    half = m // 2
    out = np.zeros((k_rows, centers.size), rows.dtype)
    for f in range(centers.size):
        s = centers[f] - half
        j0 = max(0, -s)
        j1 = min(m, n - s)
        for r in range(k_rows):
            acc = out[r, f]
            for j in range(j0, j1):
                acc += kernel[j] * rows[r, s + j]
            out[r, f] = acc
    return out

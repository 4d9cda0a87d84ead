"""The order-1 envelope operator of the fit, applied alike to the measured and the
simulated drum acceleration, and the correlation it leaves in the residuals.

It is the tracking stage's demodulator (Gaussian low-pass by normalized
convolution, invalid samples carry no weight) with a wider bandwidth than the
order tracks use: a one-second resonance crossing must keep its shape, and the
image at ``2 theta`` need not be rejected because it is the same in both
signals.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse

from pipeline.recording import Channel
from pipeline.tracking.demod import demodulate, filter_at, gaussian_bandwidth_hz, gaussian_kernel

#: Gaussian width of the envelope low-pass (s): -3 dB at about 6 Hz.
SIGMA_S = 0.03
#: Samples within this many widths of a span's edge see a truncated kernel.
EDGE_SIGMAS = 4.0


def edge_s(sigma_s: float = SIGMA_S) -> float:
    """Reach of a span's edge into the envelope (s)."""
    return EDGE_SIGMAS * sigma_s


def bandwidth_hz(sigma_s: float = SIGMA_S) -> float:
    return gaussian_bandwidth_hz(sigma_s)


def envelope(values: np.ndarray, valid: np.ndarray, t0_s: float, rate_hz: float,
             theta_rad: np.ndarray, frame_index: np.ndarray,
             sigma_s: float = SIGMA_S) -> np.ndarray:
    """Complex order-1 acceleration amplitude (m/s^2) at chosen samples.

    Parameters
    ----------
    values : ndarray (n,)
        Acceleration samples of one span (m/s^2).
    valid : ndarray (n,), bool
        Usable samples; the others carry no weight.
    t0_s, rate_hz : float
        Time of sample 0 (s) and sample rate (Hz).
    theta_rad : ndarray (n,)
        Excitation phase at the samples (rad).
    frame_index : ndarray of int
        Samples (indices into the span) at which to evaluate.
    sigma_s : float, optional
        Gaussian low-pass width (s).

    Returns
    -------
    ndarray, complex
        ``A`` with ``a = Im(A exp(i theta))``, NaN where no sample was valid.
    """
    flags = np.where(valid, 0, 1).astype(np.uint8)
    ch = Channel("drum_accel", float(t0_s), float(rate_hz), np.asarray(values, float), flags)
    t = ch.times_s()
    theta = np.asarray(theta_rad, float)

    def theta_of_t(tq: np.ndarray) -> np.ndarray:
        return np.interp(tq, t, theta)

    dem = demodulate(ch, theta_of_t, (float(t[0]), float(t[-1]) + 0.5 / rate_hz), (1.0,),
                     sigma_s, t[frame_index])
    return 2j * dem.z[:, 0]


def envelope_once(values: np.ndarray, valid: np.ndarray, rate_hz: float,
                  theta_rad: np.ndarray, frame_index: np.ndarray,
                  sigma_s: float = SIGMA_S, orders: np.ndarray | None = None) -> np.ndarray:
    """``FrameEnvelope(valid, rate_hz, theta_rad, frame_index, sigma_s).complex(values)``,
    for a signal taken once, at one demodulation phase or several.

    Building the operator costs frames x kernel complex products, worth it
    when many signals share it (the fit); for one signal and a wide kernel
    (the noise estimate's, a few hundred ms wide) the mixed samples are
    low-passed at the frames alone by
    :func:`pipeline.tracking.demod.filter_at` (a polyphase matrix product
    when the frames are evenly spaced, the convolution of the whole span
    otherwise). The same quantity, to rounding.

    Parameters
    ----------
    values, valid : ndarray (n,)
        Samples (m/s^2) and their usability.
    theta_rad : ndarray (n,) or (k, n)
        The demodulation phase (rad), or one per row.
    rate_hz : float
        Sample rate (Hz).
    frame_index : ndarray of int
        Samples (indices into the span) at which to evaluate.
    sigma_s : float, optional
        Gaussian low-pass width (s).
    orders : ndarray (k,), optional
        Demodulate at ``orders[j] * theta_rad`` (``theta_rad`` of shape (n,)),
        one row per order. Equally spaced orders share two phasor
        exponentials (a complex ``exp`` costs more than the transforms).

    Returns
    -------
    ndarray, complex, (frames,) or (k, frames)
        ``A`` (m/s^2) at the frames after removing the valid mean; NaN at
        frames without valid samples.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(4000) / 1000.0
    >>> theta = 2 * np.pi * 30.0 * t
    >>> a = envelope_once(3.0 * np.cos(theta), np.ones(t.size, bool), 1000.0,
    ...                   np.stack([theta, 1.25 * theta]), np.array([2000]), sigma_s=0.3)
    >>> np.round(np.abs(a[:, 0]), 3)
    array([3., 0.])
    """
    g, _ = gaussian_kernel(sigma_s, rate_hz)
    v = np.asarray(valid, bool)
    x = np.where(v, values, 0.0)
    mean = float(np.sum(x)) / max(int(v.sum()), 1)
    phasor = (np.exp(-1j * np.asarray(theta_rad, float)) if orders is None
              else order_phasors(np.asarray(theta_rad, float), np.asarray(orders, float)))
    y = np.where(v, x - mean, 0.0) * phasor
    # g is symmetric: the correlation centred on each frame is the convolution
    idx = np.asarray(frame_index, np.int64)
    num = filter_at(np.atleast_2d(y), g, idx).reshape(y.shape[:-1] + idx.shape)
    den = np.clip(filter_at(v.astype(float)[None, :], g, idx)[0], 0.0, None)
    ok = den > 1e-6
    return np.where(ok, 2j * num / np.where(ok, den, 1.0), np.nan)


def order_phasors(theta_rad: np.ndarray, orders: np.ndarray) -> np.ndarray:
    """``exp(-i orders[j] theta)``, (k, n): for equally spaced orders the first
    row and the step are the only exponentials, the others their products
    (rounding grows by an ulp or two a row)."""
    steps = np.diff(orders)
    if orders.size < 3 or not np.allclose(steps, steps[0], rtol=0.0, atol=1e-12):
        return np.exp(-1j * orders[:, None] * theta_rad[None, :])
    out = np.empty((orders.size, theta_rad.size), complex)
    out[0] = np.exp(-1j * orders[0] * theta_rad)
    step = np.exp(-1j * steps[0] * theta_rad)
    for j in range(1, orders.size):
        np.multiply(out[j - 1], step, out=out[j])
    return out


def variance_inflation(frame_step_s: float, sigma_s: float = SIGMA_S) -> float:
    """``1 + 2 sum_l rho(l dt)`` of white noise through the Gaussian low-pass.

    The kernel's autocorrelation is a Gaussian of width ``sigma sqrt(2)``:
    ``rho(tau) = exp(-tau^2 / (4 sigma^2))``. Frames closer than the kernel are
    not independent; this is how many of them count as one.
    """
    lags = np.arange(1, int(np.ceil(12 * sigma_s / frame_step_s)) + 1) * frame_step_s
    return float(1.0 + 2.0 * np.sum(np.exp(-(lags**2) / (4.0 * sigma_s**2))))


class FrameEnvelope:
    """:func:`envelope` of one span at fixed frames, for many signals alike.

    The fit takes the envelope of the measured and of every simulated drum
    signal over the same span, mask, demodulation phase and frames. All of it
    but the signal is fixed, and the low-pass is needed only at the frames, so
    the operator is built once as a sparse matrix (frames x samples: kernel
    weight times mixer ``exp(-i theta)`` over the mask's normalization, zero at
    invalid samples) and each signal costs one sparse product. It is the
    normalized convolution of :func:`envelope` summed at the frames, the same
    to rounding (zero padding beyond the span, as ``mode="same"``).

    Parameters
    ----------
    valid : ndarray (n,), bool
        Usable samples of the span.
    rate_hz : float
        Sample rate (Hz).
    theta_rad : ndarray (n,)
        Demodulation phase at the samples (rad).
    frame_index : ndarray of int
        Samples (indices into the span) at which to evaluate.
    sigma_s : float, optional
        Gaussian low-pass width (s).
    """

    def __init__(self, valid: np.ndarray, rate_hz: float, theta_rad: np.ndarray,
                 frame_index: np.ndarray, sigma_s: float = SIGMA_S) -> None:
        g, _ = gaussian_kernel(sigma_s, rate_hz)
        half = g.size // 2
        v = np.asarray(valid, bool)
        n = v.size
        idx = np.asarray(frame_index, np.int64)
        # Every row spans the kernel's full width in a zero-padded sample axis
        # (``half`` zeros each side): the rows are contiguous and sorted, so the
        # CSR arrays are written directly, with no COO sort, and the padding's
        # and the invalid samples' weights are explicit zeros, which add
        # nothing to any sum (the signals are zero there), so each product
        # is the same, bit for bit, as with those entries left out.
        v_pad = np.zeros(n + 2 * half)
        v_pad[half:half + n] = v
        cols = idx[:, None] + np.arange(g.size)[None, :]
        weight = g[None, :] * v_pad[cols]
        den = np.clip(weight.sum(axis=1), 0.0, None)
        ok = den > 1e-6
        # A = 2i z (convention a = Im(A exp(i theta))), the normalization folded in
        scale = np.where(ok, 2j / np.where(ok, den, 1.0), 0.0)
        mixer = np.zeros(n + 2 * half, complex)
        mixer[half:half + n] = np.exp(-1j * np.asarray(theta_rad, float))
        data = weight * mixer[cols] * scale[:, None]
        indptr = np.arange(idx.size + 1, dtype=np.int64) * g.size
        self._op = scipy.sparse.csr_matrix((data.ravel(), cols.ravel(), indptr),
                                           shape=(idx.size, n + 2 * half))
        self._half = half
        self._valid = v
        self._n_valid = max(int(v.sum()), 1)
        self._of_ones = self._op @ v_pad
        self._nan = ~ok

    def complex(self, values: np.ndarray) -> np.ndarray:
        """``A`` (m/s^2, complex) of ``values`` (n,) after removing their valid
        mean; NaN at frames without valid samples."""
        x = np.where(self._valid, values, 0.0)
        h = self._half
        x_pad = np.zeros(x.size + 2 * h)
        x_pad[h:h + x.size] = x
        out = self._op @ x_pad - (float(np.sum(x)) / self._n_valid) * self._of_ones
        out[self._nan] = np.nan
        return out

    def magnitude(self, values: np.ndarray) -> np.ndarray:
        """``|A|`` (m/s^2) of ``values`` (n,) after removing their valid mean."""
        return np.abs(self.complex(values))

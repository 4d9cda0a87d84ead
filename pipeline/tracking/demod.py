"""Complex demodulation of a channel at an order of a given phase.

``z(t) = LPF(a(t) exp(-i k theta(t)))`` with a Gaussian low-pass applied by
normalized convolution: the masked signal and the mask are filtered alike and
divided, so invalid samples (flags != 0) carry no weight and the output says
how much of the kernel's weight was valid (``support``). A Gaussian kernel is
positive (the division never meets a near-zero denominator, unlike a filter
with negative lobes) and has no side lobes in frequency.

:func:`demodulate` evaluates the convolution at the frames alone when they
are evenly spaced samples apart (else at every sample, by FFT);
:func:`demodulate_decimated` gives the same low-pass at frames a few samples
apart as a cascade of two Gaussians, the second at the frame rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sp_fft
from scipy.signal import oaconvolve

from ..recording import Channel

#: Gaussian kernel truncation, in standard deviations.
_TRUNCATE = 4.0


def gaussian_sigma_for_rejection(f_stop_hz: float, rejection: float = 1e-3) -> float:
    """Kernel width (s) whose response at ``f_stop_hz`` is ``rejection``.

    The Gaussian ``g(t) ~ exp(-t^2 / (2 sigma^2))`` has the frequency response
    ``G(f) = exp(-2 pi^2 sigma^2 f^2)``.
    """
    return float(np.sqrt(np.log(1.0 / rejection) / (2.0 * np.pi**2)) / f_stop_hz)


def gaussian_bandwidth_hz(sigma_s: float) -> float:
    """-3 dB frequency (Hz) of the Gaussian low-pass of width ``sigma_s``."""
    return float(np.sqrt(np.log(np.sqrt(2.0)) / (2.0 * np.pi**2)) / sigma_s)


def gaussian_kernel(sigma_s: float, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit-sum Gaussian ``g`` and its time derivative ``dg/dt`` (1/s), sampled."""
    half = max(1, int(np.ceil(_TRUNCATE * sigma_s * rate_hz)))
    t = np.arange(-half, half + 1) / rate_hz
    g = np.exp(-0.5 * (t / sigma_s) ** 2)
    g /= g.sum()
    return g, -t / sigma_s**2 * g


@dataclass(frozen=True)
class Demodulated:
    """Demodulated orders of one channel at the frame times.

    ``z[:, j]`` is ``LPF(a exp(-i k_j theta))`` (so the order amplitude under the
    convention ``a = Im(A exp(i k theta))`` is ``2i z``); ``dz_dt`` its time
    derivative when asked for; ``support`` (n_frames,) the valid fraction of the
    kernel weight (1 = every sample valid).
    """

    z: np.ndarray
    dz_dt: np.ndarray | None
    support: np.ndarray


def _span(channel: Channel, t_range_s: tuple[float, float], t_frames_s: np.ndarray,
          margin_s: float) -> Channel:
    """The part of ``channel`` the frames' kernels reach (``margin_s`` beyond the
    first and last frame), inside ``t_range_s``."""
    if t_frames_s.size:
        return channel.window(max(t_range_s[0], t_frames_s[0] - margin_s),
                              min(t_range_s[1], t_frames_s[-1] + margin_s))
    return channel.window(*t_range_s)


def demodulate(
    channel: Channel,
    theta_of_t,
    t_range_s: tuple[float, float],
    orders: tuple[float, ...],
    sigma_s: float,
    t_frames_s: np.ndarray,
    derivative: bool = False,
) -> Demodulated:
    """Demodulate ``channel`` at ``orders`` of ``theta`` and sample at frames.

    Parameters
    ----------
    channel : Channel
        Uniformly sampled accelerometer (m/s^2); samples with flags != 0 or
        non-finite values carry no weight.
    theta_of_t : callable
        Excitation phase (rad) at arbitrary times (s); only called inside
        ``t_range_s``.
    t_range_s : (float, float)
        Times where ``theta_of_t`` is defined; samples outside carry no weight.
    orders : tuple of float
        Orders ``k`` of the excitation.
    sigma_s : float
        Gaussian low-pass width (s).
    t_frames_s : ndarray
        Output times (s).
    derivative : bool
        Also return ``dz/dt``.
    """
    fs = channel.rate_hz
    t_frames_s = np.asarray(t_frames_s, dtype=float)
    n_frames = t_frames_s.size
    piece = _span(channel, t_range_s, t_frames_s, (_TRUNCATE + 1.0) * sigma_s)
    n_ord = len(orders)
    if n_frames == 0 or piece.values.size < 3:
        empty = np.full((n_frames, n_ord), np.nan + 0j)
        return Demodulated(empty, empty.copy() if derivative else None, np.zeros(n_frames))
    t = piece.times_s()
    v = piece.values.astype(float)
    mask = (piece.flags == 0) & np.isfinite(v)
    v = np.where(mask, v, 0.0)
    theta = theta_of_t(t)
    g, dg = gaussian_kernel(sigma_s, fs)
    # sample index nearest each frame; frames off the piece get no support
    idx = np.rint((t_frames_s - piece.t0_s) * fs).astype(np.int64)
    inside = (idx >= 0) & (idx < t.size)
    den = filter_at(mask.astype(float)[None, :], g, idx)[0]
    den = np.where(inside, np.clip(den, 0.0, None), 0.0)
    safe = np.where(den > 1e-6, den, np.nan)
    y = v[None, :] * np.exp(-1j * np.asarray(orders, float)[:, None] * theta[None, :])
    with np.errstate(invalid="ignore"):
        z = (filter_at(y, g, idx) / safe).T
        dz = None
        if derivative:
            dden = filter_at(mask.astype(float)[None, :], dg, idx)[0]
            dz = ((filter_at(y, dg, idx) - z.T * dden) / safe).T
    z[~inside] = np.nan
    if derivative:
        dz[~inside] = np.nan
    return Demodulated(z, dz, den)


#: Width of the first (full-rate) stage of :func:`demodulate_decimated`, in
#: frame intervals: its response at the frame rate is ``exp(-2 pi^2 c^2)`` =
#: 3e-9 for ``c = 1``, so nothing aliases into the band.
_STAGE1_WIDTH = 1.0
#: The second stage needs this many frames per standard deviation for its
#: sampled kernel to act as the continuous Gaussian.
_MIN_STAGE2_SAMPLES = 3.0
#: Truncation of the two stages' kernels (standard deviations): wider than the
#: single kernel's, so the cascade's own truncation leaks less (tails 4e-6).
_CASCADE_TRUNCATE = 5.0


def decimation_factor(rate_hz: float, sigma_s: float, frame_index: np.ndarray) -> int:
    """Samples per frame for :func:`demodulate_decimated`, or 1 when it does not apply.

    It applies when the frames fall on evenly spaced samples ``D > 1`` apart
    and the Gaussian spans at least ``_STAGE1_WIDTH + _MIN_STAGE2_SAMPLES``
    frame intervals per standard deviation.
    """
    idx = np.asarray(frame_index)
    if idx.size < 2:
        return 1
    d = np.diff(idx)
    step = int(d[0])
    if step < 2 or np.any(d != step):
        return 1
    if sigma_s * rate_hz < (_STAGE1_WIDTH + _MIN_STAGE2_SAMPLES) * step:
        return 1
    return step


def _kernel(sigma_s: float, rate_hz: float, truncate: float) -> np.ndarray:
    """Unit-sum Gaussian sampled at ``rate_hz``, cut at ``truncate`` widths."""
    half = max(1, int(np.ceil(truncate * sigma_s * rate_hz)))
    g = np.exp(-0.5 * (np.arange(-half, half + 1) / (sigma_s * rate_hz)) ** 2)
    return g / g.sum()


#: Orders mixed through powers of one exponential are multiples of ``1 / _QUARTER``.
_QUARTER = 4
#: :class:`OrderMixer` keeps at most this many complex samples (256 MB): a
#: long pass's exponentials are computed afresh instead.
_MIXER_KEEP = 16_000_000


class OrderMixer:
    """A phase ``theta(t)`` with its order exponentials kept for one sample grid.

    Channels sampled on the same grid (the three accelerometers of a log) and
    a second set of orders on it share one phase evaluation and one complex
    exponential: ``exp(-i m theta / 4)``, ``m = 1, 2, ...``, as successive
    products with ``exp(-i theta / 4)``.

    Parameters
    ----------
    theta_of_t : callable
        Excitation phase (rad) at times (s).
    also : tuple of float
        Orders (multiples of 0.25) a later call on the same samples will ask
        for (the noise orders): kept from the first call's chain of products,
        which passes them anyway, so the phase is exponentiated once per grid.
    """

    def __init__(self, theta_of_t, also: tuple[float, ...] = ()) -> None:
        self.theta_of_t = theta_of_t
        self._also = {int(round(_QUARTER * float(k))) for k in also}
        self._key: tuple | None = None
        self._kept: dict[int, np.ndarray] = {}

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        return self.theta_of_t(t_s)

    def powers(self, t0_s: float, rate_hz: float, n: int, wanted: list[int]
               ) -> dict[int, np.ndarray]:
        """``exp(-i m theta / 4)`` at ``t0_s + arange(n) / rate_hz`` for each ``m``
        in ``wanted``."""
        key = (float(t0_s), float(rate_hz), int(n))
        if key != self._key:
            self._key, self._kept = key, {}
        if all(m in self._kept for m in wanted):
            return self._kept
        keep = set(wanted) | set(self._kept)
        if n * len(keep | self._also) <= _MIXER_KEEP:
            keep |= self._also
        base = np.exp(-1j / _QUARTER * self.theta_of_t(t0_s + np.arange(n) / rate_hz))
        out, power = {}, base
        for m in range(1, max(keep) + 1):
            if m > 1:
                power = power * base
            if m in keep:
                out[m] = power
        if n * len(out) <= _MIXER_KEEP:
            self._kept = out
        return out


def _mix_into(out_re: np.ndarray, out_im: np.ndarray, values: np.ndarray, theta_of_t,
              t0_s: float, rate_hz: float, orders: tuple[float, ...]) -> None:
    """``out_re[j] + i out_im[j] = values exp(-i k_j theta)`` at the samples
    ``t0_s + arange(n) / rate_hz``; orders that are multiples of 0.25 from
    :class:`OrderMixer`'s powers of one exponential.

    The real ``values`` times each part: the complex product's numbers (its
    other terms are products with zero), in the real rows :func:`_stage1` reads.
    """
    quarters = [_QUARTER * float(k) for k in orders]
    if not all(q == round(q) and q > 0 for q in quarters):
        theta = theta_of_t(t0_s + np.arange(values.size) / rate_hz)
        rotations = [np.exp(-1j * float(k) * theta) for k in orders]
    else:
        mixer = theta_of_t if isinstance(theta_of_t, OrderMixer) else OrderMixer(theta_of_t)
        m = [int(round(q)) for q in quarters]
        powers = mixer.powers(t0_s, rate_hz, values.size, m)
        rotations = [powers[mj] for mj in m]
    for j, e in enumerate(rotations):
        np.multiply(values, e.real, out=out_re[j])
        np.multiply(values, e.imag, out=out_im[j])


def _stage1_width(n_taps: int, step: int, n_out: int) -> int:
    """Samples :func:`_stage1` reads for ``n_out`` outputs (a multiple of ``step``)."""
    return (n_out + -(-n_taps // step) - 1) * step


#: Outputs of :func:`_stage1` per matrix product: bounds its working memory
#: (``len(g) / step`` products per output) on a long pass.
_STAGE1_CHUNK = 16384


def _stage1(x: np.ndarray, g: np.ndarray, step: int, n_out: int) -> np.ndarray:
    """``y[:, m] = sum_u g[u] x[:, m step + u]`` for ``m < n_out``, polyphase.

    With ``g`` cut into blocks of ``step`` taps, ``G[p, s] = g[p step + s]``,
    and ``x`` (rows of :func:`_stage1_width` samples, zero beyond the data)
    into blocks, ``X[r, b, s] = x[r, b step + s]``: ``y[r, m] = sum_p M[p, r,
    m + p]`` with ``M = G X^T``, one matrix product for all rows (per chunk of
    outputs), then ``ceil(len(g) / step)`` shifted sums. The product is laid
    out block tap first so that each shifted sum reads contiguous rows.
    Real rows (the real and imaginary parts apart) take a real product, half
    the arithmetic of a complex one against the real ``g``.
    """
    n_blocks = -(-g.size // step)
    G = np.zeros(n_blocks * step)
    G[:g.size] = g
    G = G.reshape(n_blocks, step).astype(x.dtype)
    n_rows = x.shape[0]
    y = np.empty((n_rows, n_out), dtype=x.dtype)
    for c0 in range(0, n_out, _STAGE1_CHUNK):
        c1 = min(n_out, c0 + _STAGE1_CHUNK)
        n_b = c1 - c0 + n_blocks - 1
        block = x[:, c0 * step:(c0 + n_b) * step].reshape(n_rows * n_b, step)
        M = np.dot(G, block.T).reshape(n_blocks, n_rows, n_b)
        part = M[0, :, :c1 - c0].copy()
        for p in range(1, n_blocks):
            part += M[p, :, p:p + c1 - c0]
        y[:, c0:c1] = part
    return y


def _stage2(x: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The valid part of ``x`` (rows) convolved with the symmetric ``g``, by FFT."""
    n_valid = x.shape[1] - g.size + 1
    size = sp_fft.next_fast_len(x.shape[1], real=False)
    gf = sp_fft.fft(g, size)
    y = sp_fft.ifft(sp_fft.fft(x, size, axis=1) * gf[None, :], axis=1)
    return y[:, g.size - 1:g.size - 1 + n_valid]


def filter_at(rows: np.ndarray, kernel: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Each row convolved with ``kernel`` (centred, odd length) at the samples
    ``idx``, zero beyond the row: by :func:`_stage1` at those samples alone
    when they are evenly spaced, else by FFT at every sample."""
    half = kernel.size // 2
    d = np.diff(idx)
    if idx.size < 2 or d[0] < 2 or np.any(d != d[0]):
        full = oaconvolve(rows, kernel[None, :], mode="same", axes=1)
        return full[:, np.clip(idx, 0, rows.shape[1] - 1)]
    step = int(d[0])
    x = np.zeros((rows.shape[0], _stage1_width(kernel.size, step, idx.size)), rows.dtype)
    base = int(idx[0]) - half
    a, b = max(0, base), min(rows.shape[1], base + x.shape[1])
    if b > a:
        x[:, a - base:b - base] = rows[:, a:b]
    return _stage1(x, kernel[::-1], step, idx.size)


def demodulate_decimated(
    channel: Channel,
    theta_of_t,
    t_range_s: tuple[float, float],
    orders: tuple[float, ...],
    sigma_s: float,
    t_frames_s: np.ndarray,
) -> Demodulated:
    """:func:`demodulate` (without the derivative) computed at the frame rate.

    The Gaussian of width ``sigma`` is split into two Gaussians whose widths
    add in quadrature: a short one (``sigma_1`` = one frame interval) applied
    to the mixed samples and evaluated only every ``D`` samples (at the
    frames' sample phase), then the rest (``sigma_2 = sqrt(sigma^2 -
    sigma_1^2)``) at the frame rate. The first stage's response at the frame
    rate is 3e-9, so the cascade is the same low-pass as the single kernel,
    nearer the untruncated Gaussian (each stage is cut at 5 of its widths, the
    single kernel at 4), for a fraction of the arithmetic. Mask and signal pass
    the same cascade, so the normalized convolution and ``support`` keep their
    meaning.

    Parameters and result as for :func:`demodulate` (``dz_dt`` is None); where
    the frames are not evenly spaced samples apart (see
    :func:`decimation_factor`) it is :func:`demodulate` itself. An
    :class:`OrderMixer` as ``theta_of_t`` shares its exponentials between calls
    on the same samples.
    """
    fs = channel.rate_hz
    t_frames_s = np.asarray(t_frames_s, dtype=float)
    n_frames = t_frames_s.size
    piece = _span(channel, t_range_s, t_frames_s, (_CASCADE_TRUNCATE + 1.0) * sigma_s)
    n_ord = len(orders)
    if n_frames == 0 or piece.values.size < 3:
        return Demodulated(np.full((n_frames, n_ord), np.nan + 0j), None, np.zeros(n_frames))
    idx = np.rint((t_frames_s - piece.t0_s) * fs).astype(np.int64)
    step = decimation_factor(fs, sigma_s, idx)
    if step == 1:
        return demodulate(channel, theta_of_t, t_range_s, orders, sigma_s, t_frames_s)
    sigma1 = _STAGE1_WIDTH * step / fs
    g1 = _kernel(sigma1, fs, _CASCADE_TRUNCATE)
    g2 = _kernel(float(np.sqrt(sigma_s**2 - sigma1**2)), fs / step, _CASCADE_TRUNCATE)
    h1, h2 = g1.size // 2, g2.size // 2
    # Stage 1 at the centres c_m = idx[0] + (m - h2) step, m < n_out: on the
    # span x[i] = sample[i + base] it is sum_u g1[u] x[m step + u]. Samples
    # beyond the piece are zeros with zero mask, as in the single-kernel
    # convolution.
    n = piece.values.size
    n_out = n_frames + 2 * h2
    base = int(idx[0]) - h2 * step - h1
    span = (n_out - 1) * step + 2 * h1 + 1
    a, b = max(0, base), min(n, base + span)
    # the orders' real parts, their imaginary parts, then the mask; zeros up
    # to the width the polyphase stage reads
    rows = np.zeros((2 * n_ord + 1, _stage1_width(g1.size, step, n_out)))
    if b > a:
        v = piece.values[a:b].astype(float)
        mask = (piece.flags[a:b] == 0) & np.isfinite(v)
        sl = slice(a - base, b - base)
        _mix_into(rows[:n_ord, sl], rows[n_ord:2 * n_ord, sl], np.where(mask, v, 0.0),
                  theta_of_t, piece.t0_s + a / fs, fs, orders)
        rows[2 * n_ord, sl] = mask
    s1 = _stage1(rows, g1, step, n_out)
    mixed = np.empty((n_ord + 1, n_out), dtype=complex)
    mixed.real[:n_ord], mixed.imag[:n_ord] = s1[:n_ord], s1[n_ord:2 * n_ord]
    mixed[n_ord] = s1[2 * n_ord]
    s2 = _stage2(mixed, g2)
    inside = (idx >= 0) & (idx < n)
    den = np.where(inside, np.clip(s2[n_ord].real, 0.0, None), 0.0)
    safe = np.where(den > 1e-6, den, np.nan)
    with np.errstate(invalid="ignore"):
        z = s2[:n_ord].T / safe[:, None]
    z[~inside] = np.nan
    return Demodulated(z, None, den)

"""Drum-acceleration energy as a stand-in for the vibrator speed.

Used when a log has neither pass markers nor a usable speed pickup. The drum
acceleration amplitude grows about as ``omega^2`` (eccentric force
``m0r omega^2``), so the square root of the noise-corrected RMS envelope rises
about like the speed and the same on/off and band logic applies to it.
"""

from __future__ import annotations

import numpy as np

from ..recording import Channel

#: Block length of the mean-square envelope and the moving-average length (s).
BLOCK_S = 0.05
SMOOTH_S = 0.5
#: Samples squared per step: memory stays bounded on long logs.
_CHUNK = 1 << 20


def rms_envelope(channel: Channel) -> tuple[np.ndarray, np.ndarray]:
    """Moving RMS of a channel's valid samples about their median (bias removed).

    Parameters
    ----------
    channel : Channel
        Usually ``drum_accel`` (m/s^2).

    Returns
    -------
    t_s, rms : ndarray
        Block-centre times (s) and the RMS over ``SMOOTH_S`` (m/s^2); NaN where
        the smoothing window holds no valid sample.
    """
    n_blk = max(1, int(round(BLOCK_S * channel.rate_hz)))
    n = len(channel)
    n_blocks = n // n_blk
    if n_blocks == 0:
        return np.empty(0), np.empty(0)
    step = max(1, n // 200_000)
    sub = channel.values[::step][channel.valid[::step]]
    bias = float(np.median(sub)) if sub.size else 0.0
    ssq = np.zeros(n_blocks)
    cnt = np.zeros(n_blocks)
    chunk = (_CHUNK // n_blk) * n_blk
    for c0 in range(0, n_blocks * n_blk, chunk):
        c1 = min(c0 + chunk, n_blocks * n_blk)
        v = channel.values[c0:c1].astype(np.float64) - bias
        ok = channel.valid[c0:c1]
        v = np.where(ok, v, 0.0)
        b0 = c0 // n_blk
        ssq[b0:b0 + (c1 - c0) // n_blk] = (v * v).reshape(-1, n_blk).sum(axis=1)
        cnt[b0:b0 + (c1 - c0) // n_blk] = ok.reshape(-1, n_blk).sum(axis=1)
    k = max(1, int(round(SMOOTH_S / BLOCK_S)))
    kern = np.ones(k)
    # "same" centring with the blocks' own length, also for a record shorter
    # than the smoothing window (numpy's "same" would return the window's)
    lo = (k - 1) // 2
    s = np.convolve(ssq, kern, mode="full")[lo:lo + n_blocks]
    c = np.convolve(cnt, kern, mode="full")[lo:lo + n_blocks]
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt(s / c)
    rms[c == 0] = np.nan
    t = channel.t0_s + (np.arange(n_blocks) + 0.5) * n_blk / channel.rate_hz
    return t, rms


def speed_proxy(rms: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Speed-like level from an RMS envelope, with its idle level and idle edge.

    The quiet level (5th percentile: the file's idle time) is removed in
    quadrature, then the square root undoes the ``omega^2`` growth.

    Returns
    -------
    proxy : ndarray
        ``(max(rms^2 - quiet^2, 0))^(1/4)``, NaN where ``rms`` is NaN.
    idle_level : float
        Median proxy over the quiet blocks (the lowest 20 %).
    idle_edge : float
        Proxy of the quiet blocks' median excess power plus five robust
        spreads: the least level that is vibration, not noise. Judged on the
        power, where the idle noise is near Gaussian, not on the fourth root,
        which stretches it.
    """
    fin = rms[np.isfinite(rms)]
    if fin.size == 0:
        return rms.copy(), 0.0, 0.0
    quiet = float(np.percentile(fin, 5.0))
    if quiet > 0.1 * float(np.percentile(fin, 95.0)):
        quiet = 0.0  # no idle time in the file: nothing to call quiet
    power = np.maximum(rms * rms - quiet * quiet, 0.0)
    proxy = np.sqrt(np.sqrt(power))
    idle = power[np.isfinite(rms)][fin <= np.percentile(fin, 20.0)]
    med = float(np.median(idle))
    spread = float(1.4826 * np.median(np.abs(idle - med)))
    return proxy, float(med ** 0.25), float((med + 5.0 * spread) ** 0.25)

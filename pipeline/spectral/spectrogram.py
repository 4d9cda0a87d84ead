"""Spectrogram of one accelerometer for the viewer.

A 1 s Hann window gives 1 Hz bins and a -3 dB main-lobe width of 1.44 Hz
(1-2 Hz resolution: the orders of a 25-45 Hz excitation, 12-22 Hz apart, and
the engine tone stand apart); a hop of 0.5 s (50 % overlap, where the Hann
window's overlap correlation is 17 %) gives 2 frames per second, so an hour of
1 kHz log up to 250 Hz is 7200 x 251 float32 values, 7 MB per channel.

The frames are computed a piece at a time (``PIECE_SAMPLES`` samples of
frames per piece, each piece taking the ``window - hop`` samples it shares with
the next), so the float64 work arrays stay a few MB whatever the log's length;
each frame sees exactly the samples it would see in a whole-channel
computation, so the result is that of ``scipy.signal.spectrogram`` on the whole
channel.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import spectrogram as _scipy_spectrogram

from ..recording import Channel
from ..results.spectral import Spectrogram

WINDOW_S = 1.0
HOP_S = 0.5
F_MAX_HZ = 250.0
#: Frames with less valid data than this are NaN.
MIN_VALID = 0.9
#: Samples of frames (frames x window length) computed together: 8 MB of
#: float64 per work array.
PIECE_SAMPLES = 1 << 20


def _valid(values: np.ndarray, flags: np.ndarray) -> np.ndarray:
    return (flags == 0) & np.isfinite(values)


def _valid_mean(values: np.ndarray, flags: np.ndarray, piece: int) -> float:
    """Mean of the valid samples, summed in float64 a piece at a time."""
    total, count = 0.0, 0
    for a in range(0, values.size, piece):
        v = values[a:a + piece]
        ok = _valid(v, flags[a:a + piece])
        total += float(np.sum(v[ok], dtype=np.float64))
        count += int(np.count_nonzero(ok))
    return total / count if count else 0.0


def spectrogram(
    channel: Channel,
    window_s: float = WINDOW_S,
    hop_s: float = HOP_S,
    f_max_hz: float = F_MAX_HZ,
    piece_samples: int = PIECE_SAMPLES,
    max_frames: int | None = None,
) -> Spectrogram:
    """Power spectral density over time of one accelerometer, in dB.

    Parameters
    ----------
    channel : Channel
        Accelerometer (m/s^2). Invalid samples are zeroed and each frame's
        density is scaled by its valid fraction; frames below ``MIN_VALID``
        valid are NaN. The channel's valid mean is removed first.
    window_s, hop_s : float
        Hann window length and hop (s).
    f_max_hz : float
        Highest frequency kept (Hz).
    piece_samples : int
        Frames are computed in pieces of about this many frame samples
        (bounds the working memory; the result does not depend on it).
    max_frames : int or None
        At most this many frames are returned: consecutive groups of
        ``ceil(n / max_frames)`` frames are max-pooled (in dB; a group holding
        a NaN frame is NaN, as a viewer image pools it), at the mean of their
        centres. What a viewer of that width shows, in bounded memory for any
        log length.

    Returns
    -------
    Spectrogram
        ``psd_db`` (n_t, n_f) float32, dB re 1 (m/s^2)^2/Hz; ``t_s`` frame
        centres in recording time (s).
    """
    fs = channel.rate_hz
    nper = max(8, int(round(window_s * fs)))
    hop = max(1, int(round(hop_s * fs)))
    values, flags = channel.values, channel.flags
    n = values.size
    if n < nper:
        return Spectrogram(channel.name, np.zeros(0), np.zeros(0), np.zeros((0, 0), np.float32))
    mean = _valid_mean(values, flags, max(piece_samples, nper))
    n_frames = 1 + (n - nper) // hop  # frames start at k hop, as scipy's
    # scipy's own frame-centre formula, so the times are bit for bit its own
    t = np.arange(nper / 2, n - nper / 2 + 1, hop) / float(fs)
    pool = 1 if not max_frames or n_frames <= max_frames else -(-n_frames // int(max_frames))
    # whole groups per piece, so no group straddles two pieces
    per_piece = max(1, piece_samples // nper // pool) * pool
    n_out = -(-n_frames // pool)
    db = None
    f = np.zeros(0)
    for k0 in range(0, n_frames, per_piece):
        k1 = min(n_frames, k0 + per_piece)
        a, b = k0 * hop, (k1 - 1) * hop + nper  # the samples frames k0..k1-1 cover
        v = values[a:b].astype(np.float64)
        ok = _valid(v, flags[a:b])
        x = np.where(ok, v - mean, 0.0)
        f, _, sxx = _scipy_spectrogram(x, fs=fs, window="hann", nperseg=nper,
                                       noverlap=nper - hop, detrend=False,
                                       scaling="density", mode="psd")
        keep = f <= f_max_hz
        f, sxx = f[keep], sxx[keep]
        if db is None:
            db = np.empty((n_out, f.size), dtype=np.float32)
        # valid fraction of each frame of the piece
        cum = np.concatenate([[0], np.cumsum(ok)])
        starts = np.arange(k1 - k0) * hop
        frac = (cum[starts + nper] - cum[starts]) / nper
        with np.errstate(divide="ignore", invalid="ignore"):
            psd = sxx / np.where(frac > 0, frac, np.nan)[None, :]
            piece_db = 10.0 * np.log10(np.maximum(psd, 1e-30))
        piece_db[:, frac < MIN_VALID] = np.nan
        if pool == 1:
            db[k0:k1] = piece_db.T
        else:
            g0, g1 = k0 // pool, -(-k1 // pool)
            for g in range(g0, g1):  # a few hundred groups per piece at most
                db[g] = piece_db[:, g * pool - k0:min(k1, (g + 1) * pool) - k0].max(axis=1)
    if pool > 1:
        edges = np.minimum(np.arange(n_out + 1) * pool, n_frames)
        t = np.add.reduceat(t, edges[:-1]) / np.diff(edges)
    return Spectrogram(channel.name, channel.t0_s + t, f, db)

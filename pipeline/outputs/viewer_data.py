"""Arrays for the viewer, numpy only: envelopes, spectrogram image sizes, the roller drawing.

Kept apart from :mod:`pipeline.outputs.rerun.log` so it can be tested without
Rerun and run on a worker (the decimated traces travel back instead of the
full recording).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..recording import Channel, SpeedSeries
from ..results.file import Trace

#: Above this many samples a channel is drawn as a min/max envelope.
MAX_RAW_POINTS = 400_000
#: Widest spectrogram image (columns): the analysis keeps no more frames than this.
MAX_IMAGE_COLUMNS = 4000
#: Drawing dimensions of the roller sketch (m); the drawing, not the machine.
DRUM_RADIUS_M = 0.75
CHASSIS_HEIGHT_M = 2.0
ZIGZAG_TURNS = 6
#: Largest drawn drum displacement after exaggeration (m).
DRAWN_AMPLITUDE_M = 0.2


def envelope(t0_s: float, rate_hz: float, values: np.ndarray,
             max_points: int = MAX_RAW_POINTS, valid: np.ndarray | None = None,
             piece_samples: int = 1 << 20) -> tuple[np.ndarray, np.ndarray, int]:
    """Raw samples, or a min/max envelope of at most ``max_points`` points.

    The envelope interleaves each bin's minimum and maximum at the bin's
    start and middle, so one line drawn through it fills the signal's band.
    NaN samples, and samples where ``valid`` is False, are ignored; a bin with
    none left gives NaN (a gap). Bins are reduced ``piece_samples`` at a time
    in the values' own precision (a minimum or maximum is exact in it), so no
    copy of the whole channel is made.

    Returns
    -------
    t_s, values : ndarray
    decimation : int
        Raw samples per bin (1 when not decimated).
    """
    v = np.asarray(values)
    n = v.size
    if n <= max_points:
        out = v.astype(np.float64)
        if valid is not None:
            out[~np.asarray(valid, bool)] = np.nan
        return t0_s + np.arange(n) / rate_hz, out, 1
    per_bin = math.ceil(2 * n / max_points)
    n_bins = n // per_bin
    lo, hi = np.empty(n_bins), np.empty(n_bins)
    step = max(1, piece_samples // per_bin)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN bins
        for b0 in range(0, n_bins, step):
            b1 = min(n_bins, b0 + step)
            body = v[b0 * per_bin:b1 * per_bin].reshape(b1 - b0, per_bin)
            if valid is not None:
                ok = np.asarray(valid[b0 * per_bin:b1 * per_bin], bool).reshape(b1 - b0, per_bin)
                body = np.where(ok, body, np.nan)
            lo[b0:b1], hi[b0:b1] = np.nanmin(body, axis=1), np.nanmax(body, axis=1)
    t_bin = t0_s + np.arange(n_bins) * per_bin / rate_hz
    t = np.empty(2 * n_bins)
    out = np.empty(2 * n_bins)
    t[0::2], t[1::2] = t_bin, t_bin + 0.5 * per_bin / rate_hz
    out[0::2], out[1::2] = lo, hi
    return t, out, per_bin


def channel_trace(channel: Channel, max_points: int = MAX_RAW_POINTS) -> Trace:
    """A channel as drawn: raw or enveloped; invalid samples as NaN."""
    t, v, dec = envelope(channel.t0_s, channel.rate_hz, channel.values, max_points,
                         valid=channel.valid)
    return Trace(channel.name, t, v, channel.unit, dec)


def speed_trace(speed: SpeedSeries) -> Trace:
    """The speed pickup as logged (rpm), not lag corrected."""
    return Trace("vibrator_rpm", np.asarray(speed.t_s, float), np.asarray(speed.rpm, float), "rpm")


def image_widths(n_frames: int, max_columns: int = MAX_IMAGE_COLUMNS) -> tuple[int, ...]:
    """Every width (columns) :func:`.rerun.spectrogram.spectrogram_image` may give
    ``n_frames`` time frames, whatever the frequency cut: the frames max-pooled to at most
    ``max_columns``, then repeated a whole number of times (how many depends
    on the rows the cut leaves), never past ``max_columns``."""
    if n_frames < 1:
        return ()
    pool = max(1, math.ceil(n_frames / max_columns))
    width = n_frames // pool if pool > 1 else n_frames
    return tuple(width * rep for rep in range(1, max(1, max_columns // max(width, 1)) + 1))


def column_s(t_s: np.ndarray, n_cols: int) -> float:
    """Seconds per image column of a spectrogram over the frame times ``t_s``."""
    return float(t_s[-1] - t_s[0]) / n_cols


def overlay_step(col_s: float, frame_s: float | None) -> int:
    """Excitation frames per point of an order line drawn over a spectrogram
    image: two points per image column (``col_s``, s) are all a line over the
    image can show. ``frame_s`` is the excitation's frame step (s; None for
    a single frame)."""
    return max(1, int(col_s / (2.0 * (col_s if frame_s is None else frame_s))))


def to_pixels(t_s: np.ndarray, f_hz: np.ndarray, t_grid_s: np.ndarray, f_grid_hz: np.ndarray,
              n_cols: int) -> np.ndarray:
    """(t, f) to image pixel coordinates of :func:`.rerun.spectrogram.spectrogram_image`
    ((x, y) per point)."""
    t_lo, t_hi = float(t_grid_s[0]), float(t_grid_s[-1])
    f_lo, f_hi = float(f_grid_hz[0]), float(f_grid_hz[-1])
    n_rows = f_grid_hz.size
    x = (np.asarray(t_s) - t_lo) / max(t_hi - t_lo, 1e-12) * (n_cols - 1) + 0.5
    y = (f_hi - np.asarray(f_hz)) / max(f_hi - f_lo, 1e-12) * (n_rows - 1) + 0.5
    return np.column_stack([x, y])


def nice_factor(max_amplitude_m: float, drawn_m: float = DRAWN_AMPLITUDE_M) -> float:
    """Exaggeration factor from the 1-2-5 series so the largest motion draws at ~``drawn_m``."""
    if not (max_amplitude_m > 0 and math.isfinite(max_amplitude_m)):
        return 1.0
    raw = drawn_m / max_amplitude_m
    exp = math.floor(math.log10(raw))
    for m in (5, 2, 1):
        if m * 10**exp <= raw:
            return float(m * 10**exp)
    return float(10**exp)  # pragma: no cover


def zigzag(p0: np.ndarray, p1: np.ndarray, turns: int = ZIGZAG_TURNS,
           half_width_m: float = 0.12) -> np.ndarray:
    """A vertical spring drawn as a zig-zag from ``p0`` to ``p1``, per frame.

    ``p0``, ``p1`` (n, 2); returns (n, 2 * turns + 2, 2).
    """
    s = np.linspace(0.0, 1.0, 2 * turns + 2)
    side = np.zeros_like(s)
    side[1:-1] = np.where(np.arange(1, s.size - 1) % 2 == 1, 1.0, -1.0) * half_width_m
    pts = p0[:, None, :] + s[None, :, None] * (p1 - p0)[:, None, :]
    pts[..., 0] += side[None, :]
    return pts


def roller_drawing(x1_m: np.ndarray, x_m: np.ndarray, phi_rad: np.ndarray,
                   theta_rad: np.ndarray, a_m: float, b_m: float,
                   exaggeration: float) -> dict[str, np.ndarray]:
    """Line strips of the roller sketch per frame, side view, front (drum) to the right.

    Displacements are exaggerated by ``exaggeration``; the pitch is shown as the
    chassis bar's end displacements ``u2 = x - a phi`` and ``u3 = x + b phi``
    (same factor), so the drawing shows the measured point motions.

    Returns
    -------
    dict of name -> ndarray (n, n_points, 2): ``drum``, ``chassis``, ``mount``,
    ``tyre``, ``eccentric``.
    """
    n = np.asarray(x1_m).size
    e = float(exaggeration)
    drum_c = np.column_stack([np.full(n, a_m), DRUM_RADIUS_M + e * np.asarray(x1_m)])
    u2 = CHASSIS_HEIGHT_M + e * (np.asarray(x_m) - a_m * np.asarray(phi_rad))
    u3 = CHASSIS_HEIGHT_M + e * (np.asarray(x_m) + b_m * np.asarray(phi_rad))
    front = np.column_stack([np.full(n, a_m), u2])
    rear = np.column_stack([np.full(n, -b_m), u3])
    ang = np.linspace(0.0, 2 * np.pi, 25)
    circle = np.column_stack([np.cos(ang), np.sin(ang)]) * DRUM_RADIUS_M
    drum = drum_c[:, None, :] + circle[None, :, :]
    chassis = np.stack([rear, front], axis=1)
    mount = zigzag(drum_c + [0.0, 0.15 * DRUM_RADIUS_M], front)
    ground_rear = np.column_stack([np.full(n, -b_m), np.zeros(n)])
    tyre = zigzag(ground_rear, rear)
    th = np.asarray(theta_rad)
    tip = drum_c + 0.8 * DRUM_RADIUS_M * np.column_stack([np.cos(th), np.sin(th)])
    eccentric = np.stack([drum_c, tip], axis=1)
    return {"drum": drum, "chassis": chassis, "mount": mount, "tyre": tyre,
            "eccentric": eccentric}


def order1_motion(t_frames_s: np.ndarray, amplitude: np.ndarray | None, t_s: np.ndarray,
                  theta_rad: np.ndarray) -> np.ndarray:
    """Instantaneous order-1 motion ``Im(A(t) exp(i theta(t)))`` at ``t_s``.

    ``amplitude`` (complex, at ``t_frames_s``) is interpolated in real and
    imaginary parts; NaN amplitudes count as no motion. None gives zeros.
    """
    if amplitude is None:
        return np.zeros(np.asarray(t_s).size)
    a = np.nan_to_num(np.asarray(amplitude, dtype=complex))
    re = np.interp(t_s, t_frames_s, a.real)
    im = np.interp(t_s, t_frames_s, a.imag)
    return np.imag((re + 1j * im) * np.exp(1j * np.asarray(theta_rad)))


#: Buckets per second of the per-pass series (speed, amplitudes, indicators),
#: each drawn by its minimum and maximum.
SERIES_BUCKETS_HZ = 10.0


def thin_minmax(t_s: np.ndarray, values: np.ndarray,
                buckets_hz: float = SERIES_BUCKETS_HZ) -> tuple[np.ndarray, np.ndarray]:
    """A frame-rate series cut into ``1 / buckets_hz`` buckets, each kept as its
    smallest and largest value (at their own times), in time order.

    Smooth series (speed, amplitudes, indicators) draw the same line, and no
    short event (a lift-off frame, a spike) is lost; a bucket of NaN keeps one
    NaN, so gaps stay gaps. At 100 Hz frames and 10 buckets/s this is a
    fifth of the points (and of the ``.rrd`` and the memory to log it).
    """
    t = np.asarray(t_s, float)
    v = np.asarray(values, float)
    n = t.size
    if n < 3:
        return t, v
    step = int(round(1.0 / (buckets_hz * float(np.median(np.diff(t))))))
    if step <= 2 or n < 2 * step:
        return t, v
    m = n // step * step
    vb = v[:m].reshape(-1, step)
    finite = np.isfinite(vb)
    base = np.arange(vb.shape[0]) * step
    lo = base + np.argmin(np.where(finite, vb, np.inf), axis=1)
    hi = base + np.argmax(np.where(finite, vb, -np.inf), axis=1)
    idx = np.unique(np.concatenate([lo, hi, np.arange(m, n), [n - 1]]))  # the end kept
    return t[idx], v[idx]

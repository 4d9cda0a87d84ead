"""The recording's spectrograms: each channel's image with its time and
frequency labels, the tracked orders and the passes' starts drawn over it, and
how to read its colours (part of the Rerun output, with :mod:`.rerun.log`)."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import rerun as rr

from ...results.file import FileResult
from ..viewer_data import MAX_IMAGE_COLUMNS, column_s, overlay_step, to_pixels
from .layout import ticks

#: Orders drawn over the spectrograms.
OVERLAY_ORDERS = (0.5, 1.0, 2.0, 3.0)


#: The spectrograms' colour scale, in words (:func:`spectrogram_image`).
SPECTROGRAM_CAPTION = (
    "Time runs to the right (s from the log's first sample, labels under the image), "
    "frequency upwards (Hz, labels at the left). Colour: power spectral density in dB, "
    "viridis over the top 80 dB of the channel: yellow the strongest, green 20 to 40 dB "
    "below it, dark blue 80 dB or more below (the scale right of each image). White lines: the tracked orders 0.5, 1, 2, 3 "
    "of the vibrator; red: each pass's start.")


#: Dark labels: a label is drawn in its point's colour, and a light one on the
#: viewer's light label box is unreadable.
LABEL_RGB = (40, 40, 40)
PASS_LABEL_RGB = (170, 20, 20)
#: Decibels the spectrogram's colours span below the channel's strongest
#: (:func:`spectrogram_image`).
DYNAMIC_RANGE_DB = 80.0


def spectrogram_image(psd_db: np.ndarray, f_hz: np.ndarray, f_max_hz: float | None = None,
                      dynamic_range_db: float = 80.0, max_columns: int = MAX_IMAGE_COLUMNS,
                      min_aspect: float = 2.5) -> tuple[np.ndarray, np.ndarray]:
    """RGB image (rows = frequency, highest at the top; columns = time).

    Frequencies above ``f_max_hz`` are cut off (the orders of interest sit
    low in a wide band); columns are max-pooled in time to at most
    ``max_columns``, or repeated until the image is ``min_aspect`` times as
    wide as high; colours are matplotlib's viridis over the top
    ``dynamic_range_db`` of the data.

    Returns
    -------
    image : ndarray (n_f, n_cols, 3), uint8
    f_rows_hz : ndarray (n_f,)
        The frequencies of the image rows, ascending (row ``n_f - 1 - i`` is ``f_rows_hz[i]``).
    """
    p = np.asarray(psd_db)  # cut and pooled in its own precision, then widened
    f = np.asarray(f_hz, dtype=np.float64)
    if f_max_hz is not None:
        keep = f <= f_max_hz
        if np.count_nonzero(keep) >= 2:
            p, f = p[:, keep], f[keep]
    pool = max(1, math.ceil(p.shape[0] / max_columns))
    if pool > 1:
        n = p.shape[0] // pool
        p = p[: n * pool].reshape(n, pool, p.shape[1]).max(axis=1)
    p = p.astype(np.float64)
    finite = p[np.isfinite(p)]
    top = float(finite.max()) if finite.size else 0.0
    scaled = np.clip((p - (top - dynamic_range_db)) / dynamic_range_db, 0.0, 1.0)
    scaled = np.where(np.isfinite(scaled), scaled, 0.0)
    lut = (matplotlib.colormaps["viridis"](np.linspace(0, 1, 256))[:, :3] * 255).astype(np.uint8)
    img = lut[np.round(scaled * 255).astype(np.intp)].transpose(1, 0, 2)[::-1]  # (n_f, n_t, 3)
    rep = min(math.ceil(min_aspect * img.shape[0] / max(img.shape[1], 1)),
              max(1, max_columns // max(img.shape[1], 1)))
    if rep > 1:
        img = np.repeat(img, rep, axis=1)
    return np.ascontiguousarray(img), f


def _log_spectrogram_axes(rec: rr.RecordingStream, base: str, t_s: np.ndarray,
                          f_rows: np.ndarray, n_cols: int, radius: float) -> None:
    """Time and frequency labels beside the image's edges (pixel coordinates):
    frequencies left of it, times under it, clear of the picture."""
    n_rows = f_rows.size
    f_ticks = ticks(float(f_rows[0]), float(f_rows[-1]))
    t_ticks = ticks(float(t_s[0]), float(t_s[-1]))
    left = to_pixels(np.full(f_ticks.size, t_s[0]), f_ticks, t_s, f_rows, n_cols)
    left[:, 0] -= 0.03 * n_cols
    bottom = to_pixels(t_ticks, np.full(t_ticks.size, f_rows[0]), t_s, f_rows, n_cols)
    bottom[:, 1] += 0.12 * n_rows
    rec.log(f"{base}/axes", rr.Points2D(
        np.concatenate([left, bottom]), radii=radius, colors=[LABEL_RGB],
        labels=[f"{f:g} Hz" for f in f_ticks] + [f"{t:g} s" for t in t_ticks]), static=True)


def _log_colour_bar(rec: rr.RecordingStream, base: str, n_rows: int, n_cols: int,
                    radius: float) -> None:
    """The colour scale right of the image: viridis from the channel's
    strongest (top) to :data:`DYNAMIC_RANGE_DB` below it, labelled in dB."""
    width = max(4, n_cols // 40)
    lut = (matplotlib.colormaps["viridis"](np.linspace(1, 0, n_rows))[:, :3] * 255)
    bar = np.repeat(lut.astype(np.uint8)[:, None, :], width, axis=1)
    rec.log(f"{base}/colour_scale", rr.Transform3D(translation=[n_cols + 0.04 * n_cols, 0, 0]),
            static=True)
    rec.log(f"{base}/colour_scale/image", rr.Image(np.ascontiguousarray(bar)), static=True)
    steps = np.arange(0.0, DYNAMIC_RANGE_DB + 1e-9, 20.0)
    at = np.column_stack([np.full(steps.size, width + 0.05 * n_cols),
                          0.5 + steps / DYNAMIC_RANGE_DB * (n_rows - 1)])
    labels = [f"-{d:g} dB" if d else "0 dB = strongest" for d in steps]
    rec.log(f"{base}/colour_scale/labels", rr.Points2D(at, radii=radius, colors=[LABEL_RGB],
                                                       labels=labels), static=True)


def log_spectrograms(rec: rr.RecordingStream, fr: FileResult, views: list) -> None:
    ex = [(p.window, w) for p, w in zip(fr.passes, views, strict=True) if w.excited]
    w_max = max((w.omega_max_rad_s for _, w in ex), default=0.0)
    f_max = max(1.1 * max(OVERLAY_ORDERS) * w_max / (2 * np.pi), 10.0) if w_max > 0 else None
    if fr.spectrograms:
        rec.log("/spectrogram_caption", rr.TextDocument(SPECTROGRAM_CAPTION), static=True)
    for sp in fr.spectrograms:
        if sp.t_s.size < 2 or sp.f_hz.size < 2:
            continue
        img, f_rows = spectrogram_image(sp.psd_db, sp.f_hz, f_max, DYNAMIC_RANGE_DB)
        base = f"/spectrogram/{sp.channel}"
        rec.log(f"{base}/image", rr.Image(img), static=True)
        n_cols, radius = img.shape[1], max(0.5, img.shape[0] / 250)
        _log_spectrogram_axes(rec, base, sp.t_s, f_rows, n_cols, radius)
        _log_colour_bar(rec, base, f_rows.size, n_cols, radius)
        col_s = column_s(sp.t_s, n_cols)
        strips, labels = [], []
        for _, w in ex:
            # the pass's excitation frames made for this image's columns (pass_view)
            t_e, w_e, on_e = w.overlay[overlay_step(col_s, w.frame_s)]
            for k in OVERLAY_ORDERS:
                f = np.where(on_e, k * w_e / (2 * np.pi), np.nan)
                keep = np.isfinite(f) & (f <= f_rows[-1])
                if np.count_nonzero(keep) > 1:
                    strips.append(to_pixels(t_e[keep], f[keep], sp.t_s, f_rows, n_cols))
                    labels.append(f"order {k:g}")
        if strips:
            rec.log(f"{base}/orders", rr.LineStrips2D(strips, labels=labels,
                                                       colors=[(255, 255, 255, 150)],
                                                       radii=radius), static=True)
            rec.flush()
        marks = [to_pixels([w.t_start_s] * 2, [f_rows[0], f_rows[-1]], sp.t_s, f_rows, n_cols)
                 for w, _ in ex]
        if marks:
            rec.log(f"{base}/passes", rr.LineStrips2D(marks, colors=[(255, 80, 80)],
                                                      radii=radius), static=True)
            # named above the image, in a dark red the label box shows
            rec.log(f"{base}/pass_names", rr.Points2D(
                [(m[0][0], -0.06 * f_rows.size) for m in marks], radii=radius,
                colors=[PASS_LABEL_RGB], labels=[f"pass {w.index}" for w, _ in ex]),
                static=True)

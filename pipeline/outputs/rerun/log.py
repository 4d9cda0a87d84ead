"""One Rerun recording per input: signals, spectrograms, orders, fits, roller animation.

With :mod:`.rerun.layout` and :mod:`.rerun.response`, the only modules that
import ``rerun``. The recording is named after the input file. Everything is
logged column-wise (``send_columns``) on one timeline,
``time_since_first_sample`` (seconds from the file's first sample), except the
static pictures (spectrogram images, response-curve plots). Each pass's table
values are queryable at ``/passes`` (N/m, s, rad/s, as in the table). The file
is saved with an embedded blueprint (:mod:`.rerun.layout`) so it opens on the
overview, and written atomically.

Every byte of the file is written here, not by Rerun: Rerun's file sink
streams into a pipe and a thread (:mod:`.rerun.sink`) copies it into the file.
Rerun's own sink, given a file on a full disk, only logs the failure on its
writer thread and leaves a cut file; here a failed write (no space, file too
large, read-only) is an ``OSError`` from :func:`stream_rrd`. The stream stays
one Rerun stream with its footer, and memory stays what Rerun's streaming file
sink needs (the whole recording is never held: an hour's ``.rrd`` is about
110 MB).
"""

from __future__ import annotations

import os
from typing import BinaryIO

import numpy as np
import rerun as rr

from ...io.atomic import atomic_open
from ...results.file import FileResult
from ..pass_view import (
    AMPLITUDES,
    ANIMATION_RATE_HZ,  # noqa: F401 - re-exported: where the recording's constants were
    MAX_ANIMATION_FRAMES,  # noqa: F401
    SPEED_SERIES,
    file_views,
)
from ..units import without_source
from ..viewer_data import (
    CHASSIS_HEIGHT_M,
    DRUM_RADIUS_M,
    SERIES_BUCKETS_HZ,  # noqa: F401
    nice_factor,
    roller_drawing,
    thin_minmax,
)
from ..warning_lines import in_mn_per_m, warning_lines
from .layout import ACCEL_ENTITIES, TIMELINE, blueprint, compaction_plot
from .map import log_map
from .response import pass_columns, response_plot_strips, response_series
from .sink import _fd_dir, _PipeCopy
from .spectrogram import log_spectrograms
from .track import log_track

#: Rows per ``send_columns`` call of a scalar series.
SEND_ROWS = 1 << 16
#: Frames per ``send_columns`` call of a roller shape.
ANIMATION_ROWS = 1 << 12
#: Rerun's 2D views draw y downwards; the roller sketch is drawn y up.
FLIP_Y = np.array([1.0, -1.0])

COLORS = {
    "drum_accel": (220, 60, 50), "frame_front_accel": (40, 120, 220),
    "frame_rear_accel": (60, 170, 90), "pickup": (150, 150, 150), "omega": (230, 140, 20),
    "band": (230, 190, 120), "model": (30, 30, 30), "run_up": (220, 60, 50),
    "run_down": (40, 120, 220),
}
LEVEL = {"WARN": rr.TextLogLevel.WARN, "INFO": rr.TextLogLevel.INFO,
         "ERROR": rr.TextLogLevel.ERROR}


def _times(t_s: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(t_s, dtype=np.float64))]


def _series(rec: rr.RecordingStream, path: str, t_s: np.ndarray, values: np.ndarray,
            name: str, color: tuple[int, int, int], width: float = 1.0) -> None:
    """A scalar series, columnar, with its static style."""
    if np.asarray(t_s).size == 0:
        return
    # min/max aggregation: the viewer's default (average) flattens a vibration to zero
    rec.log(path, rr.SeriesLines(names=name, colors=[color], widths=width,
                                 aggregation_policy="minmax"), static=True)
    t_s, values = np.asarray(t_s), np.asarray(values)
    for i in range(0, t_s.size, SEND_ROWS):
        # in pieces, each flushed: Rerun's arrow copies of a whole 10-hour
        # series would be hundreds of MB at once
        rec.send_columns(path, indexes=_times(t_s[i:i + SEND_ROWS]),
                         columns=rr.Scalars.columns(
                             scalars=np.asarray(values[i:i + SEND_ROWS], dtype=np.float64)))
        rec.flush()


def _concat(parts: list[tuple[np.ndarray, np.ndarray]],
            thinned: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate per-pass (t, v) pieces, each thinned (:func:`thin_minmax`)
    unless ``thinned`` already, with a NaN between passes (a gap in the line)."""
    ts, vs = [], []
    for t, v in parts:
        if np.asarray(t).size == 0:
            continue
        if not thinned:
            t, v = thin_minmax(t, v)
        ts += [t, np.array([t[-1] + 1e-6])]
        vs += [v, np.array([np.nan])]
    if not ts:
        return np.empty(0), np.empty(0)
    return np.concatenate(ts), np.concatenate(vs)


def _log_signals(rec: rr.RecordingStream, fr: FileResult, views: list) -> None:
    for tr in fr.traces:
        if tr.name in ACCEL_ENTITIES:
            label = tr.name + (f" (min/max of {tr.decimation})" if tr.decimation > 1 else "")
            _series(rec, ACCEL_ENTITIES[tr.name], tr.t_s, tr.values, f"{label} m/s²",
                    COLORS[tr.name], 0.8)
    pickup = fr.trace("vibrator_rpm")
    if pickup is not None:
        _series(rec, "/speed/pickup", pickup.t_s, pickup.values * (2 * np.pi / 60),
                "speed pickup (raw, rad/s)", COLORS["pickup"], 1.5)
    style = {"omega": ("tracked ω (rad/s)", COLORS["omega"], 2.0),
             "omega_high": ("ω + 2σ", COLORS["band"], 0.8),
             "omega_low": ("ω − 2σ", COLORS["band"], 0.8)}
    for key, _ in SPEED_SERIES:
        t, v = _concat([w.speed[key] for w in views if w.excited and key in w.speed],
                       thinned=True)
        _series(rec, f"/speed/{key}", t, v, *style[key])


def _log_orders(rec: rr.RecordingStream, views: list) -> None:
    names = {"drum_x1_mm": ("drum x1 order 1 (mm)", COLORS["drum_accel"]),
             "chassis_x_mm": ("chassis x order 1 (mm)", COLORS["frame_front_accel"]),
             "chassis_phi_mrad": ("chassis φ order 1 (mrad)", COLORS["frame_rear_accel"])}
    for key, _, _ in AMPLITUDES:
        t, v = _concat([w.amplitudes[key] for w in views if key in w.amplitudes], thinned=True)
        _series(rec, f"/amplitude/{key}", t, v, *names[key], 1.5)
    ind = [w.indicators for w in views if w.indicators]
    for key, name, color in (("cmv", "CMV", (200, 80, 40)), ("rmv", "RMV", (120, 60, 160)),
                             ("ccv", "CCV", (40, 140, 140))):
        t, v = _concat([i[key] for i in ind], thinned=True)
        _series(rec, f"/indicators/{key}", t, v, name, color, 1.5)
    t, v = _concat([i["liftoff"] for i in ind], thinned=True)
    _series(rec, "/indicators/liftoff", t, v, "lift-off (1 = contact lost)", (0, 0, 0), 2.0)


def _log_response(rec: rr.RecordingStream, fr: FileResult, views: list, sweeps=None) -> None:
    if sweeps is None:
        sweeps = [w.sweeps for w in views]
    pieces = [x for p, sw in zip(fr.passes, sweeps, strict=True) for x in response_series(p, sw)]
    t, v = _concat([(a, b) for a, b, _ in pieces])
    _series(rec, "/response/a1_measured_mm", t, v, "a1 measured envelope (mm)",
            COLORS["run_up"], 1.5)
    t, v = _concat([(a, c) for a, _, c in pieces])
    _series(rec, "/response/a1_model_mm", t, v, "a1 model envelope at fitted k1 (mm)",
            COLORS["model"], 1.5)
    for p, sw in zip(fr.passes, sweeps, strict=True):
        for path, arch in response_plot_strips(p, sw):
            rec.log(f"/response_plot/pass_{p.window.index}/{path}", arch, static=True)


def _log_passes(rec: rr.RecordingStream, fr: FileResult) -> None:
    """Each pass's table values at its start, one row per pass at ``/passes``
    (columnar: ``log`` would add Rerun's wall-clock timelines to the recording)."""
    if fr.passes:
        rec.send_columns("/passes", indexes=_times(np.array([p.window.t_start_s
                                                              for p in fr.passes])),
                         columns=pass_columns(fr.passes))


def _log_compaction(rec: rr.RecordingStream, fr: FileResult) -> None:
    if not fr.passes:
        return
    for path, arch in compaction_plot(fr):
        rec.log(f"/compaction_plot/{path}", arch, static=True)
    t = np.array([0.5 * (p.window.t_start_s + p.window.t_end_s) for p in fr.passes])

    def col(key: str) -> np.ndarray:
        return np.array([float(p.result.row.get(key, np.nan)) for p in fr.passes]) / 1e6

    for key, name, color in (("k1_n_per_m", "k1 (MN/m)", (20, 20, 20)),
                             ("k1_low_n_per_m", "k1 95 % low", (120, 120, 120)),
                             ("k1_high_n_per_m", "k1 95 % high", (120, 120, 120))):
        path = f"/compaction/{key.replace('_n_per_m', '_mn_per_m')}"
        rec.log(path, rr.SeriesPoints(names=name, colors=[color], marker_sizes=4.0), static=True)
        rec.send_columns(path, indexes=_times(t), columns=rr.Scalars.columns(scalars=col(key)))


def _log_animation(rec: rr.RecordingStream, fr: FileResult, views: list) -> None:
    parts = [w for w in views if w.animated]
    total_s = sum(p.window.duration_s for p, w in zip(fr.passes, views, strict=True)
                  if w.animated)
    if not parts or total_s <= 0:
        return
    factor = nice_factor(max(w.peak_x1_m for w in parts))
    m = fr.machine or {}
    a_m, b_m = float(m.get("a_m", 1.0)), float(m.get("b_m", 2.0))
    caption = (f"Roller side view, drum at the right. Order-1 motion measured, "
               f"displacements exaggerated x{factor:g}; the line in the drum is the "
               f"eccentric's angle (phase offset unobservable without an angle sensor).")
    rec.log("/roller/caption", rr.TextDocument(caption), static=True)
    rec.log("/roller/ground", rr.LineStrips2D([[(-b_m - 1.0, 0.0), (a_m + 1.5, 0.0)]],
                                              colors=[(120, 100, 80)]), static=True)
    style = {"drum": (COLORS["drum_accel"], f"drum (x{factor:g})"),
             "chassis": ((60, 60, 60), f"chassis (x{factor:g})"),
             "mount": (COLORS["frame_front_accel"], "mounts k2"),
             "tyre": (COLORS["frame_rear_accel"], "tyres k3"),
             "eccentric": (COLORS["omega"], "eccentric angle")}
    # float32, as logged, to hold the whole file's drawing at once (~18 MB at most)
    drawn = [(w.motion[0], {name: np.asarray(pts * FLIP_Y, dtype=np.float32) for name, pts
                            in roller_drawing(*w.motion[1:], a_m, b_m, factor).items()})
             for w in parts if w.motion is not None]
    if drawn:
        t = np.concatenate([t for t, _ in drawn])
        for name in drawn[0][1]:
            # a few calls per shape for the whole file (one per pass and shape cost
            # most of the animation's time), each a (frames, points, 2) array
            # (rerun's numpy path converts it at once, a list strip by strip)
            # and flushed: rerun's copies of the whole animation at once are ~70 MB
            pts = np.concatenate([shapes[name] for _, shapes in drawn])
            for i in range(0, t.size, ANIMATION_ROWS):
                rec.send_columns(f"/roller/{name}", indexes=_times(t[i:i + ANIMATION_ROWS]),
                                 columns=rr.LineStrips2D.columns(
                                     strips=pts[i:i + ANIMATION_ROWS]))
                rec.flush()
    for name, (color, _) in style.items():
        rec.log(f"/roller/{name}", rr.LineStrips2D.from_fields(
            colors=[color], radii=0.02 if name != "drum" else 0.03), static=True)
    _log_roller_labels(rec, style, a_m, b_m)


def _log_roller_labels(rec: rr.RecordingStream, style: dict, a_m: float, b_m: float) -> None:
    """The sketch's names at fixed places clear of the drawing and of each other
    (labels on the moving strips sit at their middles, on top of one another)."""
    where = {"chassis": (0.5 * (a_m - b_m), CHASSIS_HEIGHT_M + 0.3),
             "mount": (a_m + 0.8, 0.5 * (2 * DRUM_RADIUS_M + CHASSIS_HEIGHT_M)),
             "tyre": (-b_m - 0.65, 0.5 * CHASSIS_HEIGHT_M),
             "drum": (a_m + 1.45, 1.1 * DRUM_RADIUS_M),
             "eccentric": (a_m + 1.45, 0.55 * DRUM_RADIUS_M)}
    names = [n for n in style if n in where]
    rec.log("/roller/labels", rr.Points2D([np.array(where[n]) * FLIP_Y for n in names],
                                          labels=[style[n][1] for n in names],
                                          colors=[style[n][0] for n in names], radii=0.01),
            static=True)


def _log_text(rec: rr.RecordingStream, fr: FileResult) -> None:
    items = [(d.log_time_s, d.severity, d.headline) for d in fr.diagnostics]
    for p in fr.passes:
        r = p.result
        text = f"pass {r.pass_no}: {r.status}" + (f" — {r.message}" if r.message else "")
        k1 = r.row.get("k1_n_per_m")
        if isinstance(k1, float) and np.isfinite(k1):
            text += f" (k1 = {k1 / 1e6:.1f} MN/m)"
        items.append((p.window.t_end_s, "INFO" if r.status == "ok" else "WARN", text))
    if not fr.ok:
        items.append((0.0, "ERROR", f"{fr.source}: cannot be read: {fr.reason}"))
    if not items:
        return
    items.sort(key=lambda x: x[0])
    rec.send_columns("/log", indexes=_times(np.array([x[0] for x in items])),
                     columns=rr.TextLog.columns(text=[in_mn_per_m(x[2]) for x in items],
                                                level=[LEVEL.get(x[1], "INFO") for x in items]))


def _log_warnings(rec: rr.RecordingStream, fr: FileResult) -> None:
    """The file's warnings, one line per cause (:mod:`.warning_lines`, the count
    the terminal, the report and ``summary.json`` give), as a static document:
    the viewer shows all of them as it opens."""
    lines = [without_source(w, fr.source) for w in warning_lines(fr.warnings, fr.source)]
    if not fr.ok:
        lines.insert(0, f"cannot be read: {fr.reason}")
    text = (f"**{len(lines)} warning{'s' if len(lines) != 1 else ''}** of {fr.source}, one "
            "line per cause:\n\n" + "\n".join(f"- {w}" for w in lines)) if lines else \
        f"No warning for {fr.source}."
    rec.log("/warnings", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)


def _log_all(rec: rr.RecordingStream, fr: FileResult, sweeps=None) -> None:
    # the viewer lists recordings by name: the input's file name
    rec.send_recording_name(fr.source)
    if fr.t0_ns:
        rec.send_recording_start_time_nanos(int(fr.t0_ns))
    # not at the root: every view's table would repeat it on each row
    rec.log("/about", rr.TextDocument(f"{fr.source} (sha256 {fr.sha256})"), static=True)
    _log_warnings(rec, fr)
    views = file_views(fr)
    _log_signals(rec, fr, views)
    _log_orders(rec, views)
    _log_response(rec, fr, views, sweeps)
    _log_compaction(rec, fr)
    _log_passes(rec, fr)
    log_track(rec, fr)
    log_spectrograms(rec, fr, views)
    _log_animation(rec, fr, views)
    if fr.lot_map is not None:
        log_map(rec, fr.lot_map, TIMELINE)
    _log_text(rec, fr)


def stream_rrd(fh: BinaryIO, fr: FileResult, sweeps=None) -> None:
    """Write the recording of one input into the open binary file ``fh``.

    Parameters
    ----------
    fh : binary file
        Open for writing at its start; left open (the caller flushes it).
    fr : FileResult
        The analysis of the input; a failed input gets a recording holding its
        reason as a text-log line.
    sweeps : list, optional
        Each pass's sweep envelopes, when the caller has them (the report
        draws the same); otherwise those of the passes' views
        (:func:`.pass_view.file_views`).

    Raises
    ------
    OSError
        Writing to ``fh`` failed (full disk, file size limit, read-only).
    RuntimeError
        Rerun could not open its sink.
    """
    rec = rr.RecordingStream("roller_pipeline", recording_id=f"{fr.sha256 or fr.source}")
    # the one timeline of the file: a wall-clock ``log_time`` beside it (added to
    # every ``log`` at a time, such as the map's passes) could be the one the
    # viewer opens on, where each plot spans centuries and looks empty
    rec.set_log_time_enabled(False)
    fd_dir = _fd_dir()
    if fd_dir is None:  # the pipe has no name: the recording in memory, written at the end
        mem = rec.memory_recording()
        # what save() does with a default blueprint: the default, not forced active
        rec.send_blueprint(blueprint(fr), make_active=False, make_default=True)
        try:
            _log_all(rec, fr, sweeps)
            fh.write(mem.drain_as_bytes())
        finally:
            rec.disconnect()
        return
    pipe = _PipeCopy(fh)
    try:
        # Rerun opens its own write end of the pipe by this name
        rec.save(f"{fd_dir}/{pipe.write_fd}", default_blueprint=blueprint(fr))
        try:
            _log_all(rec, fr, sweeps)
        finally:
            rec.disconnect()  # writes the footer and closes Rerun's end of the pipe
    finally:
        pipe.close()


def write_rrd(path: str | os.PathLike, fr: FileResult, sweeps=None) -> None:
    """Write the recording of one input to ``path`` (atomically, fsynced).

    Parameters
    ----------
    path : path-like
        ``DIR/<stem>.rrd``.
    fr : FileResult
        The analysis of the input; a failed input gets a recording holding its
        reason as a text-log line.
    sweeps : list, optional
        As for :func:`stream_rrd`.

    Raises
    ------
    OSError
        The file cannot be written (naming ``path``); ``path`` is then as it was.
    """
    with atomic_open(path, "wb") as fh:
        stream_rrd(fh, fr, sweeps)

"""The embedded blueprint of a recording, the static compaction plot and the plots' axes.

Part of the Rerun output (with :mod:`pipeline.outputs.rerun.log`); no other
package imports ``rerun``. Rerun's 2D views draw y downwards, so plots flip y.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun.encodings as rre

from ...results.file import FileResult, PassAnalysis
from ..lanes import pass_lanes
from ..units import interval_pct
from ..viewer_data import CHASSIS_HEIGHT_M
from ..warning_lines import warning_lines

ACCEL_ENTITIES = {
    "drum_accel": "/accel/drum",
    "frame_front_accel": "/accel/front",
    "frame_rear_accel": "/accel/rear",
}
#: The recording's timeline: seconds from the file's first sample.
TIMELINE = "time_since_first_sample"
#: Height of a static plot relative to its x span (plot units).
PLOT_ASPECT = 0.6
#: The columns the viewer's passes table shows, in order (the report's units,
#: MN/m and Hz); the SI columns of ``passes.csv`` stay queryable beside them.
SHOWN_PASS_COLUMNS = ("pass", "status", "k1_mn_per_m", "k1_low_mn_per_m", "k1_high_mn_per_m",
                      "f_op_hz", "f_n3_hz", "operating_mode", "message", "warnings")




def ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    """Round tick values between ``lo`` and ``hi``."""
    span = max(hi - lo, 1e-12)
    raw = span / n
    mag = 10 ** np.floor(np.log10(raw))
    step = min((m * mag for m in (1, 2, 5, 10) if m * mag >= raw), default=raw)
    return np.arange(np.ceil(lo / step) * step, hi + 1e-9 * span, step)


def plot_axes(x_lo: float, x_hi: float, y_hi: float, s: float, x_unit: str, y_unit: str,
          x_ticks: np.ndarray | None = None, x_labels: list[str] | None = None
          ) -> list[tuple[str, object]]:
    """Axis lines and labelled ticks of a static plot (y scaled by ``s`` and flipped).

    The x unit stands on the last tick only: a label keeps its width in pixels
    however small the view, and ``100 rad/s`` beside ``200 rad/s`` overlap in
    a plot of a grid.
    """
    xt = ticks(x_lo, x_hi) if x_ticks is None else x_ticks
    xl = ([f"{v:g}" for v in xt[:-1]] + [f"{v:g} {x_unit}".strip() for v in xt[-1:]]
          if x_labels is None else x_labels)
    yt = ticks(0.0, y_hi)
    yt = yt[yt > 0]  # the origin carries the x label
    return [
        ("axes", rr.LineStrips2D([[(x_lo, 0.0), (x_hi, 0.0)], [(x_lo, 0.0), (x_lo, -y_hi * s * 1.1)]],
                                 colors=[(90, 90, 90)], radii=0.15 * (x_hi - x_lo) / 200)),
        ("ticks", rr.Points2D(
            np.concatenate([np.column_stack([xt, np.zeros_like(xt)]),
                            np.column_stack([np.full_like(yt, x_lo), -yt * s])]),
            labels=xl + [f"{v:g} {y_unit}" for v in yt],
            radii=0.5 * (x_hi - x_lo) / 200, colors=[(90, 90, 90)])),
    ]


STATUS_RGB = {"ok": (40, 125, 40), "not_identifiable": (190, 140, 0),
              "loss_of_contact": (175, 45, 45), "model_misfit": (138, 58, 185),
              "bad_data": (120, 120, 120), "incomplete": (60, 95, 160)}


def compaction_plot(fr: FileResult) -> list[tuple[str, object]]:
    """Static 2D compaction curve: k1 per pass with its 95 % interval, status per pass.

    x is the pass number (scaled to 10 plot units per pass; where the log has
    position, each lane after a gap and its passes labelled ``L2 pass 4``), y
    is k1 (MN/m).
    A pass without k1 is a vertical line in its status colour, named, not a point at 0.
    """
    if not fr.passes:
        return []

    def val(p: PassAnalysis, key: str) -> float:
        v = p.result.row.get(key)
        return float(v) / 1e6 if isinstance(v, int | float) and np.isfinite(v) else np.nan

    n = np.array([p.result.pass_no for p in fr.passes], float)
    k1 = np.array([val(p, "k1_n_per_m") for p in fr.passes])
    lo = np.array([val(p, "k1_low_n_per_m") for p in fr.passes])
    hi = np.array([val(p, "k1_high_n_per_m") for p in fr.passes])
    top = float(np.nanmax(np.concatenate([hi, k1, [1.0]])))
    lanes = pass_lanes(fr)
    # each lane a group of its own, a pass's width apart: a lane change is a
    # gap on the axis, never a step down of one line
    shift = np.zeros(n.size) if lanes is None else 10.0 * np.array(
        [0 if lane is None else lane - 1 for lane in lanes], float)
    x = 10.0 * n + shift
    x_lo, x_hi = float(x.min()) - 10.0, float(x.max()) + 10.0
    s = PLOT_ASPECT * (x_hi - x_lo) / top
    has = np.isfinite(k1)
    # the interval in words too: a fraction of a percent is thinner than the marker
    # short: the pass is named on the axis, and a long label runs into its neighbours'
    labels = [f"{k:.1f} {interval_pct(k, a, b)}"
              for k, a, b in zip(k1[has], lo[has], hi[has], strict=True)]
    colors = [STATUS_RGB.get(p.result.status, (0, 0, 0)) for p, h in zip(fr.passes, has,
                                                                      strict=True) if h]
    out: list[tuple[str, object]] = []
    if has.any():
        out.append(("k1", rr.Points2D(np.column_stack([x[has], -k1[has] * s]), labels=labels,
                                      colors=colors, radii=0.6)))
    # a pass without k1 is a gap named by its status, not a point at zero
    gaps = [(xi, p.result) for xi, h, p in zip(x, has, fr.passes, strict=True) if not h]
    if gaps:
        out.append(("gaps", rr.LineStrips2D(
            [[(xi, 0.0), (xi, -top * s)] for xi, _ in gaps], radii=0.08,
            colors=[STATUS_RGB.get(r.status, (0, 0, 0)) for _, r in gaps])))
        out.append(("gap_labels", rr.Points2D(
            [(xi, -0.5 * top * s) for xi, _ in gaps], radii=0.3,
            labels=[f"pass {r.pass_no}: {r.status} (no k1)" for _, r in gaps],
            colors=[STATUS_RGB.get(r.status, (0, 0, 0)) for _, r in gaps])))
    bars = [[(xi, -a * s), (xi, -b * s)] for xi, a, b in zip(x, lo, hi, strict=True)
            if np.isfinite(a) and np.isfinite(b)]
    if bars:
        out.append(("interval", rr.LineStrips2D(bars, colors=[(60, 60, 60)], radii=0.2)))
    # the ticks carry the pass numbers only ("L2 pass 4" side by side ran into
    # each other); the lanes are named once under their groups
    out += plot_axes(x_lo, x_hi, top, s, "", "MN/m", x_ticks=x,
                     x_labels=[f"{int(i)}" for i in n])
    out.append(_lane_names(x, n, lanes, top * s))
    return out


def _lane_names(x: np.ndarray, n: np.ndarray, lanes: list | None, height: float
                ) -> tuple[str, object]:
    """``lane 2`` under each lane's passes, or ``pass (file order)`` under the axis."""
    if lanes is None or all(lane is None for lane in lanes):
        at, names = [(float(np.mean(x)), 0.12 * height)], ["pass (in file order)"]
    else:
        groups = sorted({lane for lane in lanes if lane is not None})
        at = [(float(np.mean([xi for xi, ln in zip(x, lanes, strict=True) if ln == g])),
               0.12 * height) for g in groups]
        names = [f"lane {g}" for g in groups]
    return ("lanes", rr.Points2D(at, labels=names, radii=0.3, colors=[(60, 60, 60)]))


def track_range_mn_per_m(fr: FileResult) -> tuple[float, float] | None:
    """The k1 axis of the track view (MN/m): the tracks' bands with a margin,
    or None without a track (the viewer's default then)."""
    lo, hi = np.inf, 0.0
    for p in fr.passes:
        tr = p.result.track
        if tr is None or not np.isfinite(tr.k1_n_per_m).any():
            continue
        lo = min(lo, float(np.nanmin(tr.k1_low_n_per_m)) / 1e6)
        hi = max(hi, float(np.nanmax(tr.k1_high_n_per_m)) / 1e6)
    if not (np.isfinite(lo) and hi > lo):
        return None
    pad = 0.08 * (hi - lo)
    return max(0.0, lo - pad), hi + pad


def amplitude_top_mm(fr: FileResult) -> float | None:
    """Top of the order-1 amplitude view (mm): the largest drawn amplitude with
    headroom, so the drum's resonance peaks are not clipped; None unknown."""
    tops = [float(np.nanmax(v[1])) for w in fr.views for v in w.amplitudes.values()
            if np.size(v[1]) and np.isfinite(v[1]).any()]
    return 1.1 * max(tops) if tops and max(tops) > 0 else None


def speed_top_rad_s(fr: FileResult) -> float | None:
    """Top of the vibrator-speed view (rad/s): the fastest tracked speed with
    headroom, so the operating speed is not drawn on the view's edge; None unknown."""
    top = max((float(w.omega_max_rad_s) for w in fr.views), default=0.0)
    return 1.15 * top if np.isfinite(top) and top > 0 else None


def _series(origin: str, name: str, y_range: tuple[float, float] | None = None,
            legend: bool = True) -> rrb.TimeSeriesView:
    """A time-series view that opens on its own recording's whole time range.

    Every recording of the pipeline shares one application id, so a viewer
    holding several uses one blueprint for all of them: absolute bounds taken
    from one file's duration would open every other file on that span. An
    independent axis with infinite bounds opens on the data of the recording
    shown (an axis linked to the global one ignores its own ``view_range``, and
    the web viewer then opens on the minute around the time cursor). The time
    cursor is still shared by every view. ``y_range``: the value axis it opens
    on (the viewer's own fit otherwise). ``legend``: False where the view's
    name says what its lines are and a legend would cover the first pass.
    """
    whole = rre.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                          end=rrb.TimeRangeBoundary.infinite())
    axis_y = rrb.ScalarAxis(range=y_range, zoom_lock=False) if y_range else None
    return rrb.TimeSeriesView(origin=origin, name=name, axis_y=axis_y,
                              axis_x=rrb.TimeAxis(link="Independent", view_range=whole),
                              plot_legend=None if legend else rrb.PlotLegend(visible=False))


def roller_bounds(fr: FileResult) -> rrb.VisualBounds2D:
    """The roller sketch's frame: ground to above the chassis, tyre to beyond the drum."""
    m = fr.machine or {}
    a_m, b_m = float(m.get("a_m", 1.0)), float(m.get("b_m", 2.0))
    # beside the drum and the tyre: room for their names
    return rrb.VisualBounds2D(x_range=[-b_m - 1.2, a_m + 2.0],
                              y_range=[-CHASSIS_HEIGHT_M - 0.6, 0.3])


def map_tab() -> rrb.Horizontal:
    """The lot's map (logs with position): geographic and top views."""
    return rrb.Horizontal(
        rrb.MapView(origin="/map/geo", name="Map: cells coloured by k1 (last; each pass on "
                    "the timeline)", zoom=20.0),
        rrb.Vertical(
            rrb.Spatial2DView(origin="/map/top", name="Top view (m, north up): last k1, "
                              "the drum's footprint moving"),
            rrb.TextDocumentView(origin="/map/caption", name="About the map"),
            row_shares=[5, 1]),
        column_shares=[1, 1],
        name="Map",
    )


def _warnings_row(fr: FileResult) -> rrb.Horizontal:
    """The file's warnings, all of them at once (a document: the text log shows
    only what came before the time cursor), beside the time-stamped log."""
    n = len(warning_lines(fr.warnings, fr.source)) + (0 if fr.ok else 1)
    return rrb.Horizontal(
        rrb.TextDocumentView(origin="/warnings", name=f"Warnings of this file ({n})"),
        rrb.TextLogView(origin="/log", name="Pass statuses and warnings, at their times"),
        column_shares=[1, 1])


def _compaction_tab(fr: FileResult) -> rrb.Vertical:
    """The compaction curve, the passes table in the report's units and the warnings."""
    return rrb.Vertical(
        rrb.Spatial2DView(origin="/compaction_plot",
                          name="Compaction curve: k1 per pass, 95 % interval, status"),
        rrb.DataframeView(origin="/passes", contents="/passes",
                          name="Passes: status, k1 and its 95 % interval (MN/m), f_op and "
                               "f_n3 (Hz)",
                          query=rrb.archetypes.DataframeQuery(
                              timeline=TIMELINE,
                              select=[TIMELINE] + [f"/passes:{c}" for c in SHOWN_PASS_COLUMNS])),
        _warnings_row(fr),
        row_shares=[3, 2, 2],
        name="Compaction",
    )


def blueprint(fr: FileResult, active_tab: int = 0) -> rrb.Blueprint:
    """The layout the recording opens with: overview, spectrograms, response, compaction."""
    overview = rrb.Vertical(
        rrb.Horizontal(
            _series(origin="/accel", name="Accelerations drum / front / rear (m/s²)"),
            rrb.Vertical(
                rrb.Spatial2DView(origin="/roller", name="Roller (measured motion, exaggerated)",
                                  visual_bounds=roller_bounds(fr)),
                rrb.TextDocumentView(origin="/roller/caption", name="About the animation"),
                row_shares=[4, 1]),
            column_shares=[3, 2]),
        _series(origin="/speed", name="Vibrator speed: pickup and tracked ω ± 2σ (rad/s)",
                y_range=(0.0, top) if (top := speed_top_rad_s(fr)) else None),
        _series(origin="/amplitude", name="Order-1 displacement amplitudes (mm, mrad)",
                y_range=(0.0, amp) if (amp := amplitude_top_mm(fr)) else None),
        _series(origin="/indicators", name="CMV / RMV / CCV and lift-off"),
        _series(origin="/k1_track", name="Stiffness along the lane: k1 (dark) and its 95 % "
                "band (light), MN/m", y_range=track_range_mn_per_m(fr), legend=False),
        _warnings_row(fr),
        row_shares=[3, 2, 2, 2, 2.5, 2],
        name="Overview",
    )
    views = [rrb.Spatial2DView(origin=f"/spectrogram/{s.channel}",
                               name=f"Spectrogram {s.channel} (time →, frequency ↑, dB colour)")
             for s in fr.spectrograms]
    spectro = rrb.Vertical(
        *views, rrb.TextDocumentView(origin="/spectrogram_caption", name="How to read them"),
        row_shares=[3] * len(views) + [1], name="Spectrograms",
    ) if views else rrb.Vertical(rrb.TextLogView(origin="/log", name="No spectrogram"),
                                 name="Spectrograms")
    plots = [rrb.Spatial2DView(origin=f"/response_plot/pass_{p.window.index}",
                               name=f"Pass {p.window.index}: a1 (mm) vs f (Hz)")
             for p in fr.passes if p.curves]
    response = rrb.Horizontal(
        rrb.Grid(*plots) if plots else rrb.TextLogView(origin="/log", name="No response curves"),
        rrb.Vertical(
            _series(origin="/response",
                    name="a1 over time: measured vs model envelope at fitted k1 (mm)"),
            rrb.Spatial2DView(origin="/compaction_plot", name="k1 per pass, 95 % interval")),
        column_shares=[3, 2],
        name="Response curves",
    )
    compaction = _compaction_tab(fr)
    tabs = [overview, spectro, response, compaction]
    if fr.lot_map is not None:
        tabs.append(map_tab())
    return rrb.Blueprint(
        rrb.Tabs(*tabs, active_tab=active_tab),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE))

"""The embedded blueprint of a recording and the static response-curve plots.

Part of the Rerun output (with :mod:`pipeline.outputs.rerun_log`); no other
package imports ``rerun``. Rerun's 2D views draw y downwards, so plots flip y.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun.encodings as rre

from .file_result import FileResult, PassAnalysis
from .viewer_data import CHASSIS_HEIGHT_M

ACCEL_ENTITIES = {
    "drum_accel": "/accel/drum",
    "frame_front_accel": "/accel/front",
    "frame_rear_accel": "/accel/rear",
}
#: Height of a response plot relative to its omega span (plot units).
PLOT_ASPECT = 0.6


def _ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    """Round tick values between ``lo`` and ``hi``."""
    span = max(hi - lo, 1e-12)
    raw = span / n
    mag = 10 ** np.floor(np.log10(raw))
    step = min((m * mag for m in (1, 2, 5, 10) if m * mag >= raw), default=raw)
    return np.arange(np.ceil(lo / step) * step, hi + 1e-9 * span, step)


def response_plot_strips(p: PassAnalysis) -> list[tuple[str, object]]:
    """Static 2D plot of a pass: measured a1 against omega, the fitted model, omega_n.

    x is omega (rad/s); y is a1 (mm) scaled to ``PLOT_ASPECT`` of the omega
    span and flipped (the view's y points down). Returns (sub-path, archetype).
    """
    curves = [c for c in p.curves if c.omega_rad_s.size > 1]
    fc = p.result.fitted_curve
    omegas = [c.omega_rad_s for c in curves] + ([fc.omega_rad_s] if fc is not None else [])
    amps = [c.a1_m for c in curves] + ([fc.a1_m] if fc is not None else [])
    if not omegas:
        return []
    w = np.concatenate(omegas)
    a = np.concatenate(amps) * 1e3
    w_lo, w_hi = float(np.nanmin(w)), float(np.nanmax(w))
    a_hi = float(np.nanmax(a[np.isfinite(a)], initial=0.0)) or 1.0
    if not np.isfinite(w_lo) or w_hi <= w_lo:
        return []
    s = PLOT_ASPECT * (w_hi - w_lo) / a_hi

    r = (w_hi - w_lo) / 500  # line radius in plot units: thin but visible

    def pts(omega: np.ndarray, a1_mm: np.ndarray) -> np.ndarray:
        return np.column_stack([omega, -a1_mm * s])

    out: list[tuple[str, object]] = []
    for c in curves:
        color = (220, 60, 50) if c.direction == "run_up" else (40, 120, 220)
        out.append((f"measured_{c.direction}", rr.LineStrips2D(
            [pts(c.omega_rad_s, c.a1_m * 1e3)], colors=[color], radii=r,
            labels=[f"{c.direction.replace('_', '-')} measured"])))
    if fc is not None:
        k1 = p.result.row.get("k1_n_per_m")
        label = "fitted model" + (f", k1 = {k1 / 1e6:.1f} MN/m"
                                  if isinstance(k1, float) and np.isfinite(k1) else "")
        out.append(("model", rr.LineStrips2D([pts(fc.omega_rad_s, fc.a1_m * 1e3)],
                                             colors=[(20, 20, 20)], radii=1.5 * r, labels=[label])))
    marks, labels = [], []
    for j in (1, 2, 3):
        wn = p.result.row.get(f"omega_n{j}_rad_s")
        if isinstance(wn, float) and np.isfinite(wn) and w_lo <= wn <= w_hi:
            # staggered heights keep the labels (drawn mid-line) apart
            marks.append([(wn, 0.0), (wn, -a_hi * s * (0.45 + 0.3 * j))])
            labels.append(f"ω_n{j} = {wn:.1f} rad/s")
    if marks:
        out.append(("natural_frequencies", rr.LineStrips2D(
            marks, colors=[(150, 40, 160)], radii=0.7 * r, labels=labels)))
    out += _axes(w_lo, w_hi, a_hi, s, "rad/s", "mm")
    return out


def _axes(x_lo: float, x_hi: float, y_hi: float, s: float, x_unit: str, y_unit: str,
          x_ticks: np.ndarray | None = None, x_labels: list[str] | None = None
          ) -> list[tuple[str, object]]:
    """Axis lines and labelled ticks of a static plot (y scaled by ``s`` and flipped)."""
    xt = _ticks(x_lo, x_hi) if x_ticks is None else x_ticks
    xl = [f"{v:g} {x_unit}" for v in xt] if x_labels is None else x_labels
    yt = _ticks(0.0, y_hi)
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
              "loss_of_contact": (175, 45, 45), "bad_data": (120, 120, 120),
              "incomplete": (60, 95, 160)}


def compaction_plot(fr: FileResult) -> list[tuple[str, object]]:
    """Static 2D compaction curve: k1 per pass with its 95 % interval, status per pass.

    x is the pass number (scaled to 10 plot units per pass), y is k1 (MN/m).
    Passes without k1 sit on the axis, labelled with their status.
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
    x = 10.0 * n
    x_lo, x_hi = 10.0 * (n.min() - 1), 10.0 * (n.max() + 1)
    s = PLOT_ASPECT * (x_hi - x_lo) / top
    # a pass without k1 sits just above the axis so its label clears the tick
    y = np.where(np.isfinite(k1), -k1 * s, -0.08 * top * s)
    labels = [f"pass {int(i)}: {k:.1f} MN/m" if np.isfinite(k) else f"pass {int(i)}: {p.result.status}"
              for i, k, p in zip(n, k1, fr.passes, strict=True)]
    colors = [STATUS_RGB.get(p.result.status, (0, 0, 0)) for p in fr.passes]
    out: list[tuple[str, object]] = [("k1", rr.Points2D(
        np.column_stack([x, y]), labels=labels, colors=colors, radii=0.6))]
    bars = [[(xi, -a * s), (xi, -b * s)] for xi, a, b in zip(x, lo, hi, strict=True)
            if np.isfinite(a) and np.isfinite(b)]
    if bars:
        out.append(("interval", rr.LineStrips2D(bars, colors=[(60, 60, 60)], radii=0.2)))
    out += _axes(x_lo, x_hi, top, s, "", "MN/m", x_ticks=x,
                 x_labels=[f"pass {int(i)}" for i in n])
    return out


def _series(origin: str, name: str, duration_s: float = 0.0) -> rrb.TimeSeriesView:
    """A time-series view that opens on the whole log.

    Absolute bounds on an independent axis: a time axis linked to the global
    one ignores its own ``view_range`` (rerun's ``TimeAxis``), and the web
    viewer then opens on the minute around the time cursor, not on the log. The
    time cursor is still shared by every view.
    """
    if duration_s > 0:
        whole = rre.TimeRange(start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
                              end=rrb.TimeRangeBoundary.absolute(seconds=float(duration_s)))
    else:
        whole = rre.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                              end=rrb.TimeRangeBoundary.infinite())
    return rrb.TimeSeriesView(origin=origin, name=name,
                              axis_x=rrb.TimeAxis(link="Independent" if duration_s > 0
                                                  else "LinkToGlobal", view_range=whole))


def roller_bounds(fr: FileResult) -> rrb.VisualBounds2D:
    """The roller sketch's frame: ground to above the chassis, tyre to beyond the drum."""
    m = fr.machine or {}
    a_m, b_m = float(m.get("a_m", 1.0)), float(m.get("b_m", 2.0))
    return rrb.VisualBounds2D(x_range=[-b_m - 0.8, a_m + 1.2],
                              y_range=[-CHASSIS_HEIGHT_M - 0.6, 0.3])


def blueprint(fr: FileResult, active_tab: int = 0) -> rrb.Blueprint:
    """The layout the recording opens with: overview, spectrograms, response, compaction."""
    overview = rrb.Vertical(
        rrb.Horizontal(
            _series(origin="/accel", name="Accelerations drum / front / rear (m/s²)", duration_s=fr.duration_s),
            rrb.Vertical(
                rrb.Spatial2DView(origin="/roller", name="Roller (measured motion, exaggerated)",
                                  visual_bounds=roller_bounds(fr)),
                rrb.TextDocumentView(origin="/roller/caption", name="About the animation"),
                row_shares=[4, 1]),
            column_shares=[3, 2]),
        _series(origin="/speed", name="Vibrator speed: pickup and tracked ω ± 2σ (rad/s)", duration_s=fr.duration_s),
        _series(origin="/amplitude", name="Order-1 displacement amplitudes", duration_s=fr.duration_s),
        _series(origin="/indicators", name="CMV / RMV / CCV and lift-off", duration_s=fr.duration_s),
        rrb.TextLogView(origin="/log", name="Warnings and pass statuses"),
        row_shares=[3, 2, 2, 2, 1.5],
        name="Overview",
    )
    spectro = rrb.Vertical(
        *[rrb.Spatial2DView(origin=f"/spectrogram/{s.channel}",
                            name=f"Spectrogram {s.channel} (time →, frequency ↑, tracked orders)")
          for s in fr.spectrograms] or [rrb.TextLogView(origin="/log", name="No spectrogram")],
        name="Spectrograms",
    )
    plots = [rrb.Spatial2DView(origin=f"/response_plot/pass_{p.window.index}",
                               name=f"Pass {p.window.index}: a1 vs ω, fitted model, ω_n")
             for p in fr.passes if p.curves]
    response = rrb.Horizontal(
        rrb.Grid(*plots) if plots else rrb.TextLogView(origin="/log", name="No response curves"),
        rrb.Vertical(
            _series(origin="/response", name="a1 measured vs fitted model (mm)", duration_s=fr.duration_s),
            rrb.Spatial2DView(origin="/compaction_plot", name="k1 per pass, 95 % interval")),
        column_shares=[3, 2],
        name="Response curves",
    )
    compaction = rrb.Vertical(
        rrb.Spatial2DView(origin="/compaction_plot",
                          name="Compaction curve: k1 per pass, 95 % interval, status"),
        rrb.TextLogView(origin="/log", name="Pass statuses"),
        name="Compaction",
    )
    return rrb.Blueprint(
        rrb.Tabs(overview, spectro, response, compaction, active_tab=active_tab),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"))

"""``report.html``: a self-contained report for readers without the Rerun viewer.

The pass table, the compaction curve with its intervals, per pass the
measured response curves with the fitted model, and the operating advice.
Figures are matplotlib PNGs (Agg canvases, no pyplot) embedded as base64; the
page loads nothing from the network.
"""

from __future__ import annotations

import base64
import html
import io
import math
import os
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from PIL import Image

from .. import __version__
from ..fit.types import CONTRACT_COLUMNS
from .file_result import FileResult, PassAnalysis
from .files import atomic_write_text

STATUS_COLORS = {"ok": "#2a7d2a", "not_identifiable": "#c08a00", "loss_of_contact": "#b03030",
                 "bad_data": "#777777", "incomplete": "#4060a0"}
TABLE_COLUMNS = ("pass", "t_start_s", "t_end_s", "status", "k1_n_per_m", "k1_low_n_per_m",
                 "k1_high_n_per_m", "omega_op_rad_s", "omega_n3_rad_s", "a1_op_mm",
                 "isolation_pct", "message")
CSS = """body{font-family:sans-serif;margin:1.5em;max-width:1200px;color:#222}
table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}
td.t{text-align:left}th{background:#eee}.warn{color:#8a5a00}.fail{color:#b03030}
img{max-width:100%}h2{border-bottom:2px solid #ccc}"""


#: Axes margins (figure fractions) of the response figures: fixed, so a figure
#: is drawn once (a tight bounding box draws it twice).
RESPONSE_MARGINS = {"left": 0.11, "right": 0.98, "bottom": 0.15, "top": 0.91}
#: Resolution of the embedded figures (dots per inch); the figures are made at
#: it, so saving them never re-lays out the text for another one.
DPI = 90
#: zlib level of the PNGs: these are small line plots, and zlib's default
#: level costs more time than it saves bytes.
PNG_COMPRESS_LEVEL = 1
#: Above this many passes the compaction curve's pass axis gets integer ticks
#: chosen by the locator instead of one per pass (they would overlap).
MAX_PASS_TICKS = 20


def _new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure on its own Agg canvas (no pyplot state to close)."""
    fig = Figure(figsize=figsize, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _png(fig: Figure) -> str:
    """The figure as a base64 PNG data URL: drawn once on its Agg canvas and
    encoded by Pillow straight from the canvas buffer."""
    fig.canvas.draw()
    return _encode(fig.canvas)


def _encode(canvas: FigureCanvasAgg) -> str:
    """What the Agg canvas holds, as a base64 PNG data URL."""
    w, h = canvas.get_width_height(physical=True)
    image = Image.frombuffer("RGBA", (w, h), canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    buf = io.BytesIO()
    image.save(buf, format="png", compress_level=PNG_COMPRESS_LEVEL)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _num(v: object) -> float:
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def _fmt(key: str, v: object) -> str:
    if isinstance(v, str):
        return v
    x = _num(v)
    if math.isnan(x):
        return ""
    if key.startswith("k1") or key.startswith("c1"):
        return f"{x / 1e6:.2f}"
    if key == "pass":
        return str(int(x))
    return f"{x:.4g}"


def compaction_figure(fr: FileResult) -> str:
    """k1 per pass with its 95 % interval, coloured by status; empty k1 marked at 0."""
    return _png(compaction_plot(fr))


def compaction_plot(fr: FileResult) -> Figure:
    """The figure of :func:`compaction_figure`, not yet drawn."""
    fig = _new_figure((7, 3.2))
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.15, top=0.91)
    ax = fig.add_subplot()
    fitted: dict[str, list[tuple[int, float, float, float]]] = {}
    for p in fr.passes:
        r = p.result.row
        n, k1 = p.result.pass_no, _num(r.get("k1_n_per_m")) / 1e6
        lo, hi = _num(r.get("k1_low_n_per_m")) / 1e6, _num(r.get("k1_high_n_per_m")) / 1e6
        color = STATUS_COLORS.get(p.result.status, "k")
        if math.isfinite(k1):
            fitted.setdefault(p.result.status, []).append(
                (n, k1, k1 - lo if math.isfinite(lo) else 0.0,
                 hi - k1 if math.isfinite(hi) else 0.0))
        else:
            ax.plot([n], [0], "x", color=color)
            ax.annotate(p.result.status, (n, 0), textcoords="offset points", xytext=(0, 6),
                        ha="center", fontsize=7, color=color)
    # one errorbar artist per status, not per pass
    for status, pts in fitted.items():
        n, k1, down, up = (list(c) for c in zip(*pts, strict=True))
        ax.errorbar(n, k1, yerr=[down, up], fmt="o", color=STATUS_COLORS.get(status, "k"),
                    capsize=4, ls="none")
    for status, color in STATUS_COLORS.items():
        if any(p.result.status == status for p in fr.passes):
            ax.plot([], [], "o", color=color, label=status)
    numbers = [p.result.pass_no for p in fr.passes]
    if len(numbers) <= MAX_PASS_TICKS:
        ax.set_xticks(numbers)
    else:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("pass")
    ax.set_ylabel("k1 (MN/m), 95 % interval")
    ax.set_title(f"{fr.source}: compaction curve")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return fig


#: Colours of the measured curves by sweep direction (matplotlib's first two).
DIRECTION_COLORS = {"run_up": "C0", "run_down": "C1"}


def _curve_extent(passes: Sequence[PassAnalysis]) -> tuple[float, float]:
    """Largest omega (rad/s) and a1 (mm) any pass draws (measured or fitted)."""
    w_max = a_max = 0.0
    for p in passes:
        arrays = [(c.omega_rad_s, c.a1_m) for c in p.curves]
        fc = p.result.fitted_curve
        if fc is not None:
            arrays.append((fc.omega_rad_s, fc.a1_m))
        for w, a in arrays:
            w, a = np.asarray(w, float), np.asarray(a, float) * 1e3
            if np.isfinite(w).any():
                w_max = max(w_max, float(np.nanmax(w)))
            if np.isfinite(a).any():
                a_max = max(a_max, float(np.nanmax(a)))
    return w_max, a_max


class ResponseCanvas:
    """The response figures of one file, on the same axes.

    Every pass of a file is drawn against the same omega and a1 scales, so the
    passes compare at a glance. The axes, ticks, labels, grid and legend are
    drawn once and kept as a background; each pass restores it and draws only
    its own lines, natural-frequency markers and title (matplotlib blitting).

    Parameters
    ----------
    passes : sequence of PassAnalysis
        The file's passes (they set the common scales); none gives 0..1 axes.
    """

    def __init__(self, passes: Sequence[PassAnalysis] = ()) -> None:
        self.fig = _new_figure((6, 3.2))
        self.fig.subplots_adjust(**RESPONSE_MARGINS)
        ax = self.ax = self.fig.add_subplot()
        ax.set_xlabel("ω (rad/s)")
        ax.set_ylabel("drum amplitude a1 (mm)")
        ax.grid(alpha=0.3)
        w_max, a_max = _curve_extent(passes)
        ax.set_xlim(0.0, 1.02 * w_max if w_max > 0 else 1.0)
        ax.set_ylim(0.0, 1.08 * a_max if a_max > 0 else 1.0)
        self._measured = {d: ax.plot([], [], ".", ms=2, alpha=0.6, color=c,
                                     label=f"{d.replace('_', '-')} measured")[0]
                          for d, c in DIRECTION_COLORS.items()}
        (self._fitted,) = ax.plot([], [], "k-", lw=1.5, label="fitted model")
        # low right stays clear: above resonance a1 tends to m0r/m1, well up the axis
        ax.legend(handles=[*self._measured.values(), self._fitted], fontsize=7,
                  loc="lower right")
        self._wn = []
        for j in (1, 2, 3):
            line = ax.axvline(0.0, color="#8040a0", ls="--", lw=0.8)
            # staggered: omega_n1 and omega_n2 lie a few rad/s apart
            note = ax.annotate(f"ω_n{j}", (0.0, 1), xycoords=("data", "axes fraction"),
                               xytext=(2, -20 if j == 2 else -10), textcoords="offset points",
                               fontsize=7,
                               color="#8040a0")
            self._wn.append((line, note))
        ax.set_title("pass", fontsize=10)  # placed now; its text changes per pass
        self._dynamic = [*self._measured.values(), self._fitted,
                         *(a for pair in self._wn for a in pair), ax.title]
        for a in self._dynamic:
            a.set_animated(True)
        self.fig.canvas.draw()
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)

    def draw(self, p: PassAnalysis) -> str | None:
        """The pass's figure as a PNG data URL, or None with nothing to show."""
        fc = p.result.fitted_curve
        if not p.curves and fc is None:
            return None
        canvas, ax = self.fig.canvas, self.ax
        canvas.restore_region(self._background)
        drawn = []
        for c in p.curves:
            line = self._measured.get(c.direction)
            if line is not None:
                line.set_data(c.omega_rad_s, c.a1_m * 1e3)
                drawn.append(line)
        if fc is not None:
            self._fitted.set_data(fc.omega_rad_s, fc.a1_m * 1e3)
            drawn.append(self._fitted)
        for j, (line, note) in enumerate(self._wn, start=1):
            wn = _num(p.result.row.get(f"omega_n{j}_rad_s"))
            if math.isfinite(wn):
                line.set_xdata([wn, wn])
                note.xy = (wn, 1)
                drawn += [line, note]
        ax.title.set_text(f"pass {p.result.pass_no}: {p.result.status}")
        for a in [*drawn, ax.title]:
            ax.draw_artist(a)
        return _encode(canvas)


def response_figure(p: PassAnalysis, canvas: ResponseCanvas | None = None) -> str | None:
    """Measured a1 against omega (run-up, run-down), fitted model, natural frequencies.

    ``canvas``: the file's :class:`ResponseCanvas` (its passes share the axes);
    by default one made for this pass alone.
    """
    return (canvas or ResponseCanvas([p])).draw(p)


def _table(rows: Sequence[Mapping[str, object]]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in TABLE_COLUMNS)
    body = []
    for r in rows:
        cells = []
        for c in TABLE_COLUMNS:
            text = html.escape(_fmt(c, r.get(c)))
            cls = ' class="t"' if c in ("status", "message") else ""
            cells.append(f"<td{cls}>{text}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def advice_lines(fr: FileResult) -> list[str]:
    """The operating advice: from the compaction curve, then each pass's advice column."""
    lines = []
    adv = getattr(fr.compaction, "advice", None)
    if isinstance(adv, str) and adv:
        lines.append(adv)
    elif isinstance(adv, list | tuple):
        lines += [str(a) for a in adv]
    for p in fr.passes:
        a = p.result.row.get("advice")
        if isinstance(a, str) and a:
            lines.append(f"pass {p.result.pass_no}: {a}")
    return lines


def file_section(fr: FileResult, rows: Sequence[Mapping[str, object]]) -> str:
    """The report's section of one input (stored with its resume record)."""
    out = [f"<h2>{html.escape(fr.source)}</h2>",
           f"<p>sha256 <code>{html.escape(fr.sha256)}</code>; machine from "
           f"{html.escape(fr.machine_source or 'n/a')}</p>"]
    if not fr.ok:
        out.append(f'<p class="fail">Cannot be read: {html.escape(fr.reason)}</p>')
        return "\n".join(out)
    out.append(_table(rows))
    out.append(f'<img alt="compaction curve" src="{compaction_figure(fr)}">')
    advice = advice_lines(fr)
    out.append("<h3>Operating advice</h3>")
    out.append("<ul>" + "".join(f"<li>{html.escape(a)}</li>" for a in advice) + "</ul>"
               if advice else "<p>No advice: no pass was fitted.</p>")
    out.append("<h3>Response curves</h3>")
    canvas = ResponseCanvas(fr.passes)
    for p in fr.passes:
        src = canvas.draw(p)
        if src:
            out.append(f'<img alt="pass {p.result.pass_no} response" src="{src}">')
    if fr.warnings:
        out.append("<h3>Warnings</h3><ul>" + "".join(
            f'<li class="warn">{html.escape(w)}</li>' for w in fr.warnings) + "</ul>")
    return "\n".join(out)


def report_html(sections: Sequence[str]) -> str:
    """The HTML text of the report from the inputs' sections, in input order."""
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             "<title>Roller field test: pass results</title>", f"<style>{CSS}</style>",
             "</head><body>", "<h1>Roller field test: pass results</h1>",
             f"<p>pipeline {html.escape(__version__)}; k1 in MN/m; a subset of the "
             f"{len(CONTRACT_COLUMNS)} contract columns of passes.csv.</p>"]
    parts += list(sections)
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_report(out_dir: str | os.PathLike, sections: Sequence[str]) -> None:
    """Write ``DIR/report.html`` atomically."""
    atomic_write_text(os.path.join(os.fspath(out_dir), "report.html"), report_html(sections))

"""The lot's compaction curve in the report's map section, lane by lane.

A log of a lot rolls its lanes one after the other: drawn in file order, the
first pass of a new lane reads as the soil softening. Here each lane's passes
(:mod:`.lanes`) are counted over that lane (1st, 2nd, ...) and each point is
the mean ``k1`` of the cells that pass measured (with its SD over them, and
the gain over the lane's previous pass on the cells both measured). Without
lanes the points are the cells' own pass numbers (a cell's n-th pass), never
the file's order.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..units import fmt
from .canvas import new_figure, png


@dataclass(frozen=True)
class CurvePoint:
    """One pass over a lane: its number over the lane (``x``), the analysis
    pass, the cells with a ``k1`` and their mean and SD (N/m), the gain over
    the lane's previous pass on the cells both measured (%)."""

    lane: int | None
    x: int
    pass_no: int | None
    cells: int
    k1_mean_n_per_m: float
    k1_sd_n_per_m: float
    gain_pct: float | None


def _point(lane, x, pass_no, cp, at, prev) -> tuple[CurvePoint, dict]:
    k1 = cp.k1_n_per_m[at]
    now = dict(zip(cp.cell[at].tolist(), k1.tolist(), strict=True))
    both = [c for c in now if c in prev]
    gain = (100.0 * (np.mean([now[c] for c in both]) / np.mean([prev[c] for c in both]) - 1)
            if both else None)
    return CurvePoint(lane, x, pass_no, int(k1.size),
                      float(k1.mean()) if k1.size else math.nan,
                      float(k1.std(ddof=1)) if k1.size > 1 else math.nan,
                      None if gain is None else float(gain)), now


def lane_curves(lot_map, lanes: Sequence[int | None] | None,
                pass_nos: Sequence[int]) -> list[CurvePoint]:
    """The curve's points: per lane (in lane order) its passes over the lane,
    or without ``lanes`` per cell pass number (lane None)."""
    cp = lot_map.passes
    has = np.isfinite(cp.k1_n_per_m)
    out: list[CurvePoint] = []
    if lanes is None:
        prev: dict = {}
        for x in range(1, int(cp.coverage.max(initial=0)) + 1):
            point, prev = _point(None, x, None, cp, (cp.coverage == x) & has, prev)
            out.append(point)
        return out
    groups: dict[int, list[int]] = {}
    for lane, n in zip(lanes, pass_nos, strict=True):
        if lane is not None:
            groups.setdefault(int(lane), []).append(int(n))
    for lane in sorted(groups):
        prev = {}
        for x, n in enumerate(groups[lane], start=1):
            point, prev = _point(lane, x, n, cp, (cp.pass_no == n) & has, prev)
            out.append(point)
    return out


def curve_plot(points: Sequence[CurvePoint]):
    """One line per lane (a matplotlib Figure, not yet drawn): mean cell k1 per
    pass over the lane with its SD over the cells; None without a point with k1."""
    if not any(p.cells for p in points):
        return None
    fig = new_figure((6.5, 3.6))
    fig.set_layout_engine("constrained")
    ax = fig.subplots()
    lanes = sorted({p.lane for p in points}, key=lambda v: (v is None, v or 0))
    for i, lane in enumerate(lanes):
        pts = [p for p in points if p.lane == lane and p.cells]
        label = ("every cell, by its own pass number" if lane is None else
                 f"lane {lane}: passes {', '.join(str(p.pass_no) for p in pts)}")
        ax.errorbar([p.x for p in pts], [p.k1_mean_n_per_m / 1e6 for p in pts],
                    yerr=[0.0 if math.isnan(p.k1_sd_n_per_m) else p.k1_sd_n_per_m / 1e6
                          for p in pts], marker="o", capsize=3, color=f"C{i % 10}", label=label)
    ax.set_xlabel("pass over the lane" if lanes != [None] else "the cell's pass number")
    ax.set_ylabel("mean k1 of the cells (MN/m), bars: SD")
    ax.set_xticks(sorted({p.x for p in points}))
    ax.set_title("The lot's compaction curve, lane by lane" if lanes != [None]
                 else "The lot's compaction curve, by each cell's pass")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    return fig


def curve_html(points: Sequence[CurvePoint]) -> list[str]:
    """The figure and its table (lane, pass over the lane, pass, cells, mean, SD, gain)."""
    if not points:
        return []
    fig = curve_plot(points)
    out = [f'<img alt="the lot\'s compaction curve, lane by lane" src="{png(fig)}">'] if fig \
        else []
    out.append("<table><thead><tr><th>lane</th><th>pass over the lane</th><th>pass</th>"
               "<th>cells with k1</th><th>mean k1 (MN/m)</th><th>SD (MN/m)</th>"
               "<th>gain on the same cells</th></tr></thead><tbody>")
    for p in points:
        mean = "" if math.isnan(p.k1_mean_n_per_m) else fmt(p.k1_mean_n_per_m / 1e6)
        sd = "" if math.isnan(p.k1_sd_n_per_m) else fmt(p.k1_sd_n_per_m / 1e6)
        gain = "" if p.gain_pct is None else f"{p.gain_pct:+.1f} %"
        lane = "all" if p.lane is None else str(p.lane)
        no = "" if p.pass_no is None else str(p.pass_no)
        out.append(f"<tr><td>{html.escape(lane)}</td><td>{p.x}</td><td>{no}</td>"
                   f"<td>{p.cells}</td><td>{mean}</td><td>{sd}</td><td>{gain}</td></tr>")
    out.append("</tbody></table>")
    return out

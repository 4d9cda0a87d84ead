"""The report's compaction curves: one file's, and the lot's across files.

k1 per pass with its 95 % interval. Intervals of a fraction of a percent are
thinner than a marker, so each point also carries its interval in words
(``±0.1 %``). A pass without k1 is a marked gap (a band in its status colour,
named), never a point at zero; the line through the passes breaks there.

Where the log has position, the passes carry their lane (:mod:`.lanes`): a
line joins the passes of one lane only, in the lane's colour, so a lane
change is never drawn as the soil softening; the lot's curve then counts
passes over each lane (1st, 2nd, ...). Without lanes the passes stand in
file order, and the axis says so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..units import interval_pct, mn_per_m, number, status_color
from .canvas import new_figure, png

#: Above this many passes the pass axis gets integer ticks chosen by the locator
#: (one per pass would overlap), and the points lose their interval labels.
MAX_PASS_TICKS = 20
#: Headroom above the highest interval (fraction of it): room for the labels.
HEADROOM = 0.18


def pass_points(passes: Sequence[Mapping[str, object]]) -> list[dict[str, object]]:
    """Per pass: number, status, lane (None: unknown), k1 and its interval in
    MN/m (NaN when empty).

    ``passes``: rows (or the report's per-pass data) with ``pass``, ``status``,
    ``k1_n_per_m``, ``k1_low_n_per_m``, ``k1_high_n_per_m`` and optionally ``lane``.
    """
    return [{"pass": int(number(r.get("pass"))), "status": str(r.get("status", "")),
             "lane": r.get("lane"),
             **{k: mn_per_m(number(r.get(f"{k}_n_per_m")))
                for k in ("k1", "k1_low", "k1_high")}} for r in passes]


def by_lane(points: Sequence[Mapping[str, object]]) -> list[tuple[int, list[dict]]]:
    """``(lane, points)`` in lane order, each point with ``x`` its pass over
    the lane (1, 2, ...); empty when no point has a lane."""
    lanes: dict[int, list[dict]] = {}
    for p in points:
        if p.get("lane") is not None:
            pts = lanes.setdefault(int(p["lane"]), [])  # type: ignore[call-overload]
            pts.append({**p, "x": len(pts) + 1})
    return sorted(lanes.items())


def _lane_label(lane: int, pts: Sequence[Mapping[str, object]]) -> str:
    nos = [int(p["pass"]) for p in pts]  # type: ignore[call-overload]
    return f"lane {lane}: passes {', '.join(map(str, nos))}"


def _x(p: Mapping[str, object]) -> float:
    return float(p.get("x", p["pass"]))  # type: ignore[arg-type]


def _has_k1(p: Mapping[str, object]) -> bool:
    return math.isfinite(float(p["k1"]))  # type: ignore[arg-type]


def _runs(points: Sequence[Mapping[str, object]]) -> list[list[Mapping[str, object]]]:
    """Consecutive passes with k1: the pieces of the line, broken at each gap."""
    runs: list[list[Mapping[str, object]]] = [[]]
    for p in points:
        if _has_k1(p):
            runs[-1].append(p)
        elif runs[-1]:
            runs.append([])
    return [r for r in runs if r]


def _draw_series(ax, points, color: str | None, label: str | None, labels: bool) -> None:
    """Line pieces, interval bars and markers of one file's passes with k1."""
    for run in _runs(points):
        ax.plot([_x(p) for p in run], [p["k1"] for p in run], "-", lw=1, alpha=0.5,
                color=color or "#555555")
    if color and label:  # the legend's entry: the file's marker and line
        ax.plot([], [], "o-", color=color, label=label)
    # one errorbar call per look (colour, fill): a call per pass costs more than
    # drawing it, and the points of one file never overlap
    groups: dict[tuple[str, str], list[tuple[float, float, float, float]]] = {}
    for p in points:
        if not _has_k1(p):
            continue
        k1, lo, hi = (float(p[k]) for k in ("k1", "k1_low", "k1_high"))  # type: ignore[arg-type]
        c = color or status_color(str(p["status"]))
        down, up = (k1 - lo if math.isfinite(lo) else 0.0), (hi - k1 if math.isfinite(hi) else 0.0)
        # a k1 outside ok (a wide, honest interval) is drawn hollow
        face = c if p["status"] == "ok" else "white"
        groups.setdefault((c, face), []).append((_x(p), k1, down, up))
        if labels:
            ax.annotate(f"{k1:.1f} {interval_pct(k1, lo, hi)}", (_x(p), k1),
                        textcoords="offset points", xytext=(8, 4), fontsize=7, color=c)
    for (c, face), pts in groups.items():
        x, k1s, down, up = zip(*pts, strict=True)
        ax.errorbar(x, k1s, yerr=[down, up], fmt="o", color=c, mfc=face,
                    capsize=6, elinewidth=2.2, capthick=2.2, ms=6, ls="none")


def _draw_gaps(ax, points) -> None:
    """A band in the status colour, named inside the axes, for each pass without k1."""
    for p in points:
        if _has_k1(p):
            continue
        c = status_color(str(p["status"]))
        ax.axvspan(p["pass"] - 0.35, p["pass"] + 0.35, color=c, alpha=0.13, lw=0)
        ax.text(p["pass"], 0.5, f"pass {p['pass']}: {p['status']} (no k1)", rotation=90,
                ha="center", va="center", fontsize=7, color=c, transform=ax.get_xaxis_transform())


def _pass_axis(ax, numbers: Sequence[int]) -> None:
    if not numbers:
        return
    ax.set_xlim(min(numbers) - 0.6, max(numbers) + (1.0 if len(numbers) <= MAX_PASS_TICKS else 0.6))
    if len(set(numbers)) <= MAX_PASS_TICKS:
        ax.set_xticks(sorted(set(numbers)))
    else:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("pass")


def _k1_axis(ax, series: Sequence[Sequence[Mapping[str, object]]]) -> None:
    tops = [float(p[k]) for pts in series for p in pts for k in ("k1", "k1_high")  # type: ignore[arg-type]
            if math.isfinite(float(p[k]))]  # type: ignore[arg-type]
    ax.set_ylim(0.0, (1.0 + HEADROOM) * max(tops))
    ax.set_ylabel("k1 (MN/m), bars: 95 % interval")
    ax.grid(alpha=0.3)


def compaction_plot(points: Sequence[Mapping[str, object]], title: str) -> Figure | None:
    """One file's compaction curve (not yet drawn); None when no pass has k1."""
    if not any(_has_k1(p) for p in points):
        return None
    fig = new_figure((7, 3.2))
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.15, top=0.9)
    ax = fig.add_subplot()
    _draw_gaps(ax, points)
    labels = len(points) <= MAX_PASS_TICKS
    lanes = by_lane(points)
    for lane, pts in lanes:
        # x stays the pass number here: each lane's own line, in its colour
        _draw_series(ax, [{k: v for k, v in p.items() if k != "x"} for p in pts],
                     f"C{(lane - 1) % 10}", _lane_label(lane, pts), labels)
    if not lanes:
        _draw_series(ax, points, None, None, labels=labels)
    _pass_axis(ax, [int(p["pass"]) for p in points])  # type: ignore[call-overload]
    if not lanes:
        ax.set_xlabel("pass, in file order (no position in the log: lanes unknown)")
    _k1_axis(ax, [points])
    ax.set_title(title, fontsize=10)
    if not lanes:
        statuses = sorted({str(p["status"]) for p in points if _has_k1(p)})
        for s in statuses:
            ax.plot([], [], "o", color=status_color(s),
                    mfc=status_color(s) if s == "ok" else "white", label=s)
    ax.legend(fontsize=7, loc="upper left")
    return fig


def lot_plot(files: Sequence[tuple[str, Sequence[Mapping[str, object]]]]) -> Figure | None:
    """The lot's compaction curve: every file's passes with k1 on one set of axes."""
    series = [(name, pts) for name, pts in files if any(_has_k1(p) for p in pts)]
    if not series:
        return None
    fig = new_figure((7, 3.4))
    fig.subplots_adjust(left=0.09, right=0.66, bottom=0.15, top=0.9)
    ax = fig.add_subplot()
    drawn = []
    for name, pts in series:
        lanes = by_lane(pts)
        # a file with lanes: one curve per lane over its passes; else file order
        for lane, lp in lanes or [(None, pts)]:
            label = name if lane is None else f"{name} {_lane_label(lane, lp)}"
            _draw_series(ax, lp, f"C{len(drawn) % 10}", label, labels=False)
            drawn.append(lp)
    any_lanes = any(by_lane(pts) for _, pts in series)
    _pass_axis(ax, [int(_x(p)) for lp in drawn for p in lp])
    ax.set_xlabel("pass over the lane (files without position: pass in file order)"
                  if any_lanes else "pass, in file order (no position: lanes unknown)")
    _k1_axis(ax, [pts for _, pts in series])
    ax.set_title("The lot: k1 per pass, lane by lane" if any_lanes else
                 "The lot: k1 per pass, every file", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return fig


def figure_src(fig: Figure | None) -> str | None:
    """The figure as a PNG data URL (drawn once), or None."""
    return None if fig is None else png(fig)

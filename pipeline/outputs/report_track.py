"""The report's stiffness-track figures: ``k1`` along each pass with its 95 %
band, weak points marked, on one scale per file (drawn once, blitted per pass;
the title is the figure's HTML caption, :func:`track_title`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .file_result import PassAnalysis
from .report_canvas import encode, new_figure

TRACK_MARGINS = {"left": 0.11, "right": 0.98, "bottom": 0.16, "top": 0.9}
K1_COLOR, BAND_COLOR, WEAK_COLOR = "#146e3c", "#8cc8a0", "#d08020"


def _extent(passes: Sequence[PassAnalysis]) -> tuple[float, float, float]:
    """Longest track (s) and the k1 range (MN/m) over the file's tracks."""
    t_max, lo, hi = 0.0, np.inf, 0.0
    for p in passes:
        if not has_track(p):
            continue
        tr = p.result.track
        t_max = max(t_max, float(tr.t_s[-1] - tr.t_s[0]))
        lo = min(lo, float(np.nanmin(tr.k1_low_n_per_m)) / 1e6)
        hi = max(hi, float(np.nanmax(tr.k1_high_n_per_m)) / 1e6)
    return t_max, (lo if np.isfinite(lo) else 0.0), hi


def has_track(p: PassAnalysis) -> bool:
    """Whether the pass has a stiffness track with a k1 to show."""
    tr = p.result.track
    return tr is not None and bool(np.isfinite(tr.k1_n_per_m).any())


def track_title(p: PassAnalysis) -> str:
    """The pass's track figure in a line (its HTML caption): evidence, basis, CV."""
    tr = p.result.track
    cv = p.result.row.get("k1_track_cv", float("nan"))
    return (f"pass {p.result.pass_no}: k1 along the pass ({tr.evidence}, c1 and scale from "
            f"{tr.basis}; CV {100 * float(cv):.1f} %)")


class TrackCanvas:
    """The track figures of one file on common axes (see :class:`ResponseCanvas`):
    the axes and the legend drawn once, each pass's lines on the kept background."""

    def __init__(self, passes: Sequence[PassAnalysis]) -> None:
        self.fig = new_figure((6.2, 2.4))
        self.fig.subplots_adjust(**TRACK_MARGINS)
        ax = self.ax = self.fig.add_subplot()
        t_max, lo, hi = _extent(passes)
        pad = 0.05 * max(hi - lo, 1e-3)
        ax.set_xlim(0.0, max(t_max, 1.0))
        ax.set_ylim(max(lo - pad, 0.0), hi + pad if hi > 0 else 1.0)
        ax.set_xlabel("time in steady operation (s)", fontsize=8)
        ax.set_ylabel("k1 (MN/m)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        (self._k1,) = ax.plot([], [], "-", lw=1.2, color=K1_COLOR, label="k1 along the pass")
        (self._lo,) = ax.plot([], [], "-", lw=0.7, color=BAND_COLOR, label="95 % interval")
        (self._hi,) = ax.plot([], [], "-", lw=0.7, color=BAND_COLOR)
        (self._weak,) = ax.plot([], [], ".", ms=3, color=WEAK_COLOR,
                                label="weak point (95 % interval beyond ±25 %)")
        # in a row above the axes: it hides no part of a track, and stays in the
        # background drawn once
        ax.legend(handles=[self._k1, self._lo, self._weak], fontsize=6.5, ncols=3,
                  loc="lower right", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.2,
                  frameon=False)
        self._dynamic = [self._k1, self._lo, self._hi, self._weak]
        for a in self._dynamic:
            a.set_animated(True)
        self.fig.canvas.draw()
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)

    def draw(self, p: PassAnalysis) -> str | None:
        """The pass's track as a PNG data URL, or None without one."""
        if not has_track(p):
            return None
        tr = p.result.track
        canvas, ax = self.fig.canvas, self.ax
        canvas.restore_region(self._background)
        t = tr.t_s - tr.t_s[0]
        self._k1.set_data(t, tr.k1_n_per_m / 1e6)
        self._lo.set_data(t, tr.k1_low_n_per_m / 1e6)
        self._hi.set_data(t, tr.k1_high_n_per_m / 1e6)
        weak = tr.flag == "weak"
        self._weak.set_data(t[weak], tr.k1_n_per_m[weak] / 1e6)
        for a in self._dynamic:
            ax.draw_artist(a)
        return encode(canvas)

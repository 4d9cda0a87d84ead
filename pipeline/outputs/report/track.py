"""The report's stiffness-track figures: ``k1`` along each pass with its 95 %
band, against the log's time (and, where the log has position, metres along
the lane on the top axis), on one k1 scale per file.

Beside the track stands what it is compared with: the pass's own ``k1`` and
interval as a grey band (none for a pass without ``k1``: its track is drawn
as track evidence only, and said so). Soft zones (:mod:`pipeline.fit.track_zones`)
are shaded and named with their span; a track that disagrees with its pass
beyond their intervals is marked in the figure. The figure's title is its
HTML caption (:func:`track_title`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ...fit.track_zones import SoftZone, pass_level, soft_zones, track_disagreement
from ...results.file import PassAnalysis
from ..units import number
from .canvas import encode, new_figure
from .story import no_k1_words

TRACK_MARGINS = {"left": 0.11, "right": 0.98, "bottom": 0.17, "top": 0.8}
K1_COLOR, BAND_COLOR, WEAK_COLOR = "#146e3c", "#8cc8a0", "#d08020"
PASS_COLOR, ZONE_COLOR, ALARM_COLOR = "#777777", "#d04040", "#b03030"
#: Metres along the lane at the seconds of the log (None: no position).
Distance = Callable[[PassAnalysis, np.ndarray], np.ndarray] | None


def _k1_range(passes: Sequence[PassAnalysis]) -> tuple[float, float]:
    """The k1 range (MN/m) over the file's tracks and their passes' intervals."""
    lo, hi = np.inf, 0.0
    for p in passes:
        if not has_track(p):
            continue
        tr = p.result.track
        lo = min(lo, float(np.nanmin(tr.k1_low_n_per_m)) / 1e6)
        hi = max(hi, float(np.nanmax(tr.k1_high_n_per_m)) / 1e6)
        for key in ("k1_low_n_per_m", "k1_high_n_per_m"):
            v = number(p.result.row.get(key)) / 1e6
            if math.isfinite(v):
                lo, hi = min(lo, v), max(hi, v)
    return (lo if np.isfinite(lo) else 0.0), hi


def has_track(p: PassAnalysis) -> bool:
    """Whether the pass has a stiffness track with a k1 to show."""
    tr = p.result.track
    return tr is not None and bool(np.isfinite(tr.k1_n_per_m).any())


def zones_of(p: PassAnalysis) -> list[SoftZone]:
    """The pass's soft zones, as its warnings name them."""
    return soft_zones(p.result.track, *pass_level(p.result.row, p.result.track))


def zone_text(z: SoftZone, p: PassAnalysis, distance: Distance = None) -> str:
    """``t=10.6–13.3 s (8.4–11.4 m along the lane), -38 %``."""
    text = f"t={z.t_start_s:.1f}–{z.t_end_s:.1f} s"
    if distance is not None:
        a, b = distance(p, np.array([z.t_start_s, z.t_end_s]))
        if np.isfinite(a) and np.isfinite(b):
            text += f" ({a:.1f}–{b:.1f} m along the lane)"
    return text + f", {100 * z.depth:+.0f} %"


def track_title(p: PassAnalysis, distance: Distance = None) -> str:
    """The pass's track figure in a line (its HTML caption): what the track
    is, what it is compared with, what it found."""
    tr, r = p.result.track, p.result
    if math.isfinite(number(r.row.get("k1_n_per_m"))):
        cv = number(r.row.get("k1_track_cv"))
        text = (f"pass {r.pass_no} ({r.status}): k1 along the pass ({tr.evidence}, c1 and "
                f"scale from {tr.basis}; CV {100 * cv:.1f} %); grey: the pass's k1 "
                f"{number(r.row.get('k1_n_per_m')) / 1e6:.1f} MN/m and its interval")
    else:
        still = no_k1_words(p)
        text = (f"pass {r.pass_no} ({r.status}): no k1 for the pass. Track evidence only"
                + (f": {still}" if still else ""))
    zones = zones_of(p)
    if zones:
        text += "; soft zone " + ", ".join(zone_text(z, p, distance) for z in zones)
    if track_disagreement(r.row, tr):
        text += "; the track disagrees with the pass's k1 beyond their intervals (marked)"
    return text


class TrackCanvas:
    """The track figures of one file: one figure redrawn per pass, the k1
    axis the same for every pass of the file (so passes compare by eye)."""

    def __init__(self, passes: Sequence[PassAnalysis], distance: Distance = None) -> None:
        self.fig = new_figure((6.2, 2.6))
        self.distance = distance
        lo, hi = _k1_range(passes)
        pad = 0.05 * max(hi - lo, 1e-3)
        self.ylim = (max(lo - pad, 0.0), hi + pad if hi > 0 else 1.0)

    def _metres_axis(self, ax, p: PassAnalysis, t0: float, t1: float) -> None:
        """Metres along the lane on the top axis, at round values."""
        if self.distance is None:
            return
        t = np.linspace(t0, t1, 200)
        s = self.distance(p, t)
        if not np.isfinite(s).any() or np.nanmax(s) - np.nanmin(s) < 1.0:
            return
        ok = np.isfinite(s)
        span = float(np.nanmax(s) - np.nanmin(s))
        step = next(v for v in (1, 2, 5, 10, 20, 50, 100, 200, 500) if span / v <= 8)
        marks = np.arange(math.ceil(np.nanmin(s) / step) * step, np.nanmax(s) + 1e-9, step)
        order = np.argsort(s[ok], kind="stable")
        pos = np.interp(marks, s[ok][order], t[ok][order])
        top = ax.twiny()
        top.set_xlim(t0, t1)
        top.set_xticks(pos, [f"{m:g}" for m in marks])
        top.tick_params(labelsize=7)
        top.set_xlabel("metres along the lane (GNSS)", fontsize=7)

    def draw(self, p: PassAnalysis) -> str | None:
        """The pass's track as a PNG data URL, or None without one."""
        if not has_track(p):
            return None
        tr, row = p.result.track, p.result.row
        self.fig.clf()
        self.fig.subplots_adjust(**TRACK_MARGINS)
        ax = self.fig.add_subplot()
        t = np.asarray(tr.t_s, float)
        t0, t1 = float(t[0]), float(max(t[-1], t[0] + 1.0))
        ax.set_xlim(t0, t1)
        ax.set_ylim(*self.ylim)
        ax.set_xlabel("time in the log (s from its first sample)", fontsize=8)
        ax.set_ylabel("k1 (MN/m)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        k1, lo, hi = (number(row.get(k)) / 1e6 for k in
                      ("k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m"))
        handles = []
        if math.isfinite(k1):
            if math.isfinite(lo) and math.isfinite(hi):
                ax.axhspan(lo, hi, color=PASS_COLOR, alpha=0.15, lw=0)
            handles.append(ax.axhline(k1, color=PASS_COLOR, lw=1, ls="--",
                                      label="the pass's k1, 95 % band"))
        for z in zones_of(p):
            ax.axvspan(z.t_start_s, z.t_end_s, color=ZONE_COLOR, alpha=0.12, lw=0)
            ax.text(0.5 * (z.t_start_s + z.t_end_s), self.ylim[0], f"soft {100 * z.depth:+.0f} %",
                    ha="center", va="bottom", fontsize=7, color=ZONE_COLOR)
        handles += ax.plot(t, tr.k1_n_per_m / 1e6, "-", lw=1.2, color=K1_COLOR,
                           label="track k1" if math.isfinite(k1) else "track k1 (evidence only)")
        handles += ax.plot(t, tr.k1_low_n_per_m / 1e6, "-", lw=0.7, color=BAND_COLOR,
                           label="its 95 % interval")
        ax.plot(t, tr.k1_high_n_per_m / 1e6, "-", lw=0.7, color=BAND_COLOR)
        weak = tr.flag == "weak"
        if weak.any():
            handles += ax.plot(t[weak], tr.k1_n_per_m[weak] / 1e6, ".", ms=3, color=WEAK_COLOR,
                               label="weak (interval beyond ±25 %)")
        if track_disagreement(row, tr):
            ax.text(0.99, 0.97, "track ≠ pass k1 beyond their intervals", ha="right", va="top",
                    fontsize=7, color=ALARM_COLOR, transform=ax.transAxes, weight="bold")
        ax.legend(handles=handles, fontsize=6.5, ncols=len(handles), loc="lower left",
                  bbox_to_anchor=(0.0, 1.0 if self.distance is None else 1.22),
                  borderaxespad=0.2, frameon=False)
        self._metres_axis(ax, p, t0, t1)
        self.fig.canvas.draw()
        return encode(self.fig.canvas)

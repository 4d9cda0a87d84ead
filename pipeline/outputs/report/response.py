"""The report's response figures: what the ``k1`` fit compares, pass by pass.

Points are the measured order-1 drum envelope of the run-up and the run-down;
solid lines the model's envelope at the fitted ``k1`` under the same tracked
excitation (:mod:`pipeline.fit.sweep_envelopes`), which is what the fit compares. The
dashed grey line is the steady-state response at the fitted ``k1``: drawn for
reference and labelled as such, since a sweep lasting about a second never
reaches it. A pass without a reported ``k1`` shows its measured curves only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ...results.file import PassAnalysis
from ...results.fit import SweepEnvelopes
from ..units import TWO_PI, mn_per_m, number
from .canvas import Stamp, encode, new_figure

#: Axes margins (figure fractions): fixed, so a figure is drawn once (a tight
#: bounding box draws it twice).
RESPONSE_MARGINS = {"left": 0.1, "right": 0.98, "bottom": 0.28, "top": 0.88}
#: Measured points and model lines by sweep direction.
MEASURED_COLORS = {"run_up": "#5fb6ff", "run_down": "#ffb36b"}
MODEL_COLORS = {"run_up": "#0b3d91", "run_down": "#a33f00"}
STEADY_LABEL = "steady state at fitted k1 (not what the fit compares)"
NATURAL_COLOR = "#8040a0"


def _has_k1(p: PassAnalysis) -> bool:
    k1 = number(p.result.row.get("k1_n_per_m"))
    return math.isfinite(k1) and k1 > 0


def _arrays(p: PassAnalysis, sweeps: Sequence[SweepEnvelopes]):
    """(omega rad/s, a1 mm) of everything the pass's figure draws."""
    out = [(c.omega_rad_s, c.a1_m * 1e3) for c in p.curves]
    out += [(s.omega_rad_s, s.simulated_a1_m * 1e3) for s in sweeps]
    out += [(s.omega_rad_s, s.measured_a1_m * 1e3) for s in sweeps if s.measured_a1_m is not None]
    fc = p.result.fitted_curve
    if fc is not None and _has_k1(p):
        out.append((fc.omega_rad_s, fc.a1_m * 1e3))
    return out


def _extent(items) -> tuple[float, float]:
    """Largest frequency (Hz) and a1 (mm) over the file's passes."""
    f_max = a_max = 0.0
    for p, sweeps in items:
        for w, a in _arrays(p, sweeps):
            w, a = np.asarray(w, float), np.asarray(a, float)
            if np.isfinite(w).any():
                f_max = max(f_max, float(np.nanmax(w)) / TWO_PI)
            if np.isfinite(a).any():
                a_max = max(a_max, float(np.nanmax(a)))
    return f_max, a_max


def response_title(p: PassAnalysis) -> str:
    """The pass's response figure in a line (its HTML caption): status and k1."""
    r = p.result
    what = (f"k1 = {mn_per_m(number(r.row.get('k1_n_per_m'))):.1f} MN/m" if _has_k1(p)
            else "no k1 reported: measured only, no model")
    return f"pass {r.pass_no}: {r.status}; {what}"


class ResponseCanvas:
    """The response figures of one file, on the same axes.

    Every pass of a file is drawn against the same frequency and a1 scales, so
    the passes compare at a glance. The axes, ticks, labels, grid and legend
    are drawn once and kept as a background; each pass restores it and draws
    only its own lines and natural-frequency markers (matplotlib blitting).
    No text is laid out per pass (see :mod:`.report.canvas`): the legend sits
    below the axes in the background, the ``f_n`` labels are stamps, and the
    pass's title is its caption (:func:`response_title`).

    Parameters
    ----------
    passes : sequence of PassAnalysis
        The file's passes (they set the common scales); none gives 0..1 axes.
    sweeps : sequence of sequences of SweepEnvelopes, optional
        Per pass, the envelopes the fit compares (same order as ``passes``).
    """

    def __init__(self, passes: Sequence[PassAnalysis] = (),
                 sweeps: Sequence[Sequence[SweepEnvelopes]] | None = None) -> None:
        sweeps = list(sweeps) if sweeps is not None else [()] * len(passes)
        self.fig = new_figure((6.2, 4.3))
        self.fig.subplots_adjust(**RESPONSE_MARGINS)
        ax = self.ax = self.fig.add_subplot()
        ax.set_xlabel("excitation frequency f (Hz)")
        ax.set_ylabel("drum amplitude a1 (mm)")
        top = ax.secondary_xaxis("top", functions=(lambda f: f * TWO_PI, lambda w: w / TWO_PI))
        top.set_xlabel("ω (rad/s)", fontsize=8)
        top.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        f_max, a_max = _extent(zip(passes, sweeps, strict=True))
        ax.set_xlim(0.0, 1.02 * f_max if f_max > 0 else 1.0)
        ax.set_ylim(0.0, 1.08 * a_max if a_max > 0 else 1.0)
        legend = self._add_lines()
        self._wn = [(ax.axvline(0.0, color=NATURAL_COLOR, ls=":", lw=0.8), _natural_label(ax, j))
                    for j in (1, 2, 3)]
        self._dynamic = [*self._measured.values(), *self._model.values(), self._steady,
                         *(a for pair in self._wn for a in pair)]
        for a in self._dynamic:
            a.set_animated(True)
        self.fig.canvas.draw()
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
        self._legend = legend  # outside the axes: part of the kept background
        self._stamps = [Stamp(self.fig, note) for _, note in self._wn]

    def _add_lines(self):
        """The pass's (empty) lines and their legend."""
        ax, d = self.ax, ("run_up", "run_down")
        # a thin model line over broad light points (zorder): where the two agree
        # both stay visible, the line inside the band of points
        self._measured = {k: ax.plot([], [], ".", ms=5, color=MEASURED_COLORS[k],
                                     label=f"{k.replace('_', '-')}: measured envelope")[0]
                          for k in d}
        self._model = {k: ax.plot([], [], "-", lw=1.0, color=MODEL_COLORS[k], zorder=2.5,
                                  label=f"{k.replace('_', '-')}: model envelope (fitted)")[0]
                       for k in d}
        (self._steady,) = ax.plot([], [], "--", lw=1.0, color="#888888", label=STEADY_LABEL)
        # below the axes, where no line of any pass runs: inside them it hid the
        # lines of the passes whose response lies there; drawn once with the axes
        # (column by column: run-up and the steady state, then run-down)
        return ax.legend(handles=[self._measured[d[0]], self._model[d[0]], self._steady,
                                  self._measured[d[1]], self._model[d[1]]], fontsize=6.5, ncols=2,
                         loc="upper center", bbox_to_anchor=(0.5, -0.14), frameon=False)

    def _lines(self, p: PassAnalysis, sweeps: Sequence[SweepEnvelopes]) -> list:
        """Set the pass's data on its lines; the lines to draw."""
        drawn = []
        env = {s.direction: s for s in sweeps}
        for c in p.curves:
            s = env.get(c.direction)
            line = self._measured.get(c.direction)
            if line is None:
                continue
            if s is not None and s.measured_a1_m is not None:
                line.set_data(s.omega_rad_s / TWO_PI, s.measured_a1_m * 1e3)
            else:  # the order tracker's envelope: the raw drum did not reach the outputs
                line.set_data(c.omega_rad_s / TWO_PI, c.a1_m * 1e3)
            drawn.append(line)
        for d, s in env.items():
            if d in self._model:
                self._model[d].set_data(s.omega_rad_s / TWO_PI, s.simulated_a1_m * 1e3)
                drawn.append(self._model[d])
        fc = p.result.fitted_curve
        if fc is not None and _has_k1(p):
            self._steady.set_data(fc.omega_rad_s / TWO_PI, fc.a1_m * 1e3)
            drawn.append(self._steady)
        return drawn

    def _natural(self, p: PassAnalysis) -> tuple[list, list[tuple[Stamp, int]]]:
        """The natural-frequency lines to draw, and their labels' stamps with
        their shifts (pixels) from where the stamps were rendered."""
        lines, labels = [], []
        to_px = self.ax.transData.transform
        x_ref = to_px((0.0, 0.0))[0]  # the stamps were rendered at f = 0
        for j, ((line, note), stamp) in enumerate(zip(self._wn, self._stamps, strict=True), 1):
            wn = number(p.result.row.get(f"omega_n{j}_rad_s"))
            if not (math.isfinite(wn) and _has_k1(p)):
                continue
            line.set_xdata([wn / TWO_PI] * 2)
            dx = round(to_px((wn / TWO_PI, 0.0))[0] - x_ref)
            # the label at the whole pixel it is pasted at: what a full draw shows
            note.xy = (self.ax.transData.inverted().transform((x_ref + dx, 0.0))[0], 1)
            lines.append(line)
            labels.append((stamp, dx))
        return lines, labels

    def draw(self, p: PassAnalysis, sweeps: Sequence[SweepEnvelopes] = ()) -> str | None:
        """The pass's figure as a PNG data URL, or None with nothing to show."""
        if not p.curves and not sweeps:
            return None
        canvas, ax = self.fig.canvas, self.ax
        canvas.restore_region(self._background)
        lines, labels = self._natural(p)
        # in the order a whole draw stacks them (zorder, then as added); the
        # labels (text, zorder 3) above the lines
        for a in sorted(self._lines(p, sweeps) + lines, key=lambda a: a.get_zorder()):
            ax.draw_artist(a)
        for stamp, dx in labels:
            stamp.paste(canvas, dx)
        return encode(canvas)


def _natural_label(ax, j: int):
    """The label of the j-th natural frequency's line, at the axes' top (f = 0 until set)."""
    # staggered: f_n1 and f_n2 lie a fraction of a hertz apart
    return ax.annotate(f"f_n{j}", (0.0, 1), xycoords=("data", "axes fraction"),
                       xytext=(2, -10 - 10 * (j - 1)), textcoords="offset points",
                       fontsize=7, color=NATURAL_COLOR)

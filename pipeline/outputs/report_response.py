"""The report's response figures: what the ``k1`` fit compares, pass by pass.

Points are the measured order-1 drum envelope of the run-up and the run-down;
solid lines the model's envelope at the fitted ``k1`` under the same tracked
excitation (:mod:`.response_envelopes`), which is what the fit compares. The
dashed grey line is the steady-state response at the fitted ``k1``: drawn for
reference and labelled as such, since a sweep lasting about a second never
reaches it. A pass without a reported ``k1`` shows its measured curves only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .file_result import PassAnalysis
from .report_canvas import encode, new_figure
from .report_units import TWO_PI, mn_per_m, number
from .response_envelopes import SweepEnvelopes

#: Axes margins (figure fractions): fixed, so a figure is drawn once (a tight
#: bounding box draws it twice).
RESPONSE_MARGINS = {"left": 0.1, "right": 0.98, "bottom": 0.14, "top": 0.8}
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


class ResponseCanvas:
    """The response figures of one file, on the same axes.

    Every pass of a file is drawn against the same frequency and a1 scales, so
    the passes compare at a glance. The axes, ticks, labels, grid and legend
    are drawn once and kept as a background; each pass restores it and draws
    only its own lines, natural-frequency markers and title (matplotlib
    blitting).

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
        self.fig = new_figure((6.2, 3.5))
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
        d = ("run_up", "run_down")
        # a thin model line over broad light points (zorder): where the two agree
        # both stay visible, the line inside the band of points
        self._measured = {k: ax.plot([], [], ".", ms=5, color=MEASURED_COLORS[k],
                                     label=f"{k.replace('_', '-')}: measured envelope")[0]
                          for k in d}
        self._model = {k: ax.plot([], [], "-", lw=1.0, color=MODEL_COLORS[k], zorder=2.5,
                                  label=f"{k.replace('_', '-')}: model envelope (fitted)")[0]
                       for k in d}
        (self._steady,) = ax.plot([], [], "--", lw=1.0, color="#888888", label=STEADY_LABEL)
        # low right stays clear: above resonance a1 tends to m0r/m1, well up the axis
        legend = ax.legend(handles=[self._measured[d[0]], self._model[d[0]], self._measured[d[1]],
                                    self._model[d[1]], self._steady], fontsize=6.5,
                           loc="lower right")
        self._wn = []
        for j in (1, 2, 3):
            line = ax.axvline(0.0, color=NATURAL_COLOR, ls=":", lw=0.8)
            # staggered: f_n1 and f_n2 lie a fraction of a hertz apart
            note = ax.annotate(f"f_n{j}", (0.0, 1), xycoords=("data", "axes fraction"),
                               xytext=(2, -10 - 10 * (j - 1)), textcoords="offset points",
                               fontsize=7, color=NATURAL_COLOR)
            self._wn.append((line, note))
        ax.set_title("pass", fontsize=9)  # placed now; its text changes per pass
        self._dynamic = [*self._measured.values(), *self._model.values(), self._steady,
                         *(a for pair in self._wn for a in pair), ax.title, legend]
        for a in self._dynamic:
            a.set_animated(True)
        self.fig.canvas.draw()
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)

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

    def _natural(self, p: PassAnalysis) -> list:
        drawn = []
        for j, (line, note) in enumerate(self._wn, start=1):
            wn = number(p.result.row.get(f"omega_n{j}_rad_s"))
            if math.isfinite(wn) and _has_k1(p):
                line.set_xdata([wn / TWO_PI] * 2)
                note.xy = (wn / TWO_PI, 1)
                drawn += [line, note]
        return drawn

    def draw(self, p: PassAnalysis, sweeps: Sequence[SweepEnvelopes] = ()) -> str | None:
        """The pass's figure as a PNG data URL, or None with nothing to show."""
        if not p.curves and not sweeps:
            return None
        canvas, ax = self.fig.canvas, self.ax
        canvas.restore_region(self._background)
        # in the order a whole draw stacks them (zorder, then as added)
        drawn = sorted(self._lines(p, sweeps) + self._natural(p), key=lambda a: a.get_zorder())
        r = p.result
        k1 = number(r.row.get("k1_n_per_m"))
        what = (f"k1 = {mn_per_m(k1):.1f} MN/m" if _has_k1(p)
                else "no k1 reported: measured only, no model")
        ax.title.set_text(f"pass {r.pass_no}: {r.status}; {what}")
        # the legend last, over the lines, as a whole draw stacks it
        for a in [*drawn, ax.title, ax.get_legend()]:
            ax.draw_artist(a)
        return encode(canvas)

"""The recording's response plots and per-pass results: what the fit compares, as in the report.

Each pass's static 2D plot shows the measured order-1 drum envelope of its
sweeps and, where the pass reports a ``k1``, the model's envelope under the
same tracked excitation (:mod:`pipeline.fit.sweep_envelopes`) and the steady-state
curve, labelled as not what the fit compares. Labels stand in a legend column
at the plot's right and in one row per natural frequency above the plot, so
none sits on a curve or on another label. Rerun's 2D views draw y downwards,
so plots flip y.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import rerun as rr

from ...results.file import PassAnalysis
from ...results.fit import SweepEnvelopes
from ..units import TWO_PI, number
from ..warning_lines import in_mn_per_m
from .layout import plot_axes, ticks

#: Height of a response plot relative to its omega span (plot units).
PLOT_ASPECT = 0.6
MEASURED_RGB = {"run_up": (110, 168, 220), "run_down": (246, 165, 90)}
MODEL_RGB = {"run_up": (11, 61, 145), "run_down": (163, 63, 0)}
STEADY_RGB = (140, 140, 140)
NATURAL_RGB = (150, 40, 160)


def _has_k1(p: PassAnalysis) -> bool:
    k1 = number(p.result.row.get("k1_n_per_m"))
    return math.isfinite(k1) and k1 > 0


def _measured(p: PassAnalysis, sweeps: Sequence[SweepEnvelopes]):
    """(direction, omega rad/s, a1 mm) of the measured envelopes: the fit's own
    operator where the raw drum reached the outputs, else the order tracker's."""
    env = {s.direction: s for s in sweeps if s.measured_a1_m is not None}
    out = []
    for c in p.curves:
        if c.omega_rad_s.size < 2:
            continue
        s = env.get(c.direction)
        out.append((c.direction, s.omega_rad_s, s.measured_a1_m * 1e3) if s is not None
                   else (c.direction, c.omega_rad_s, c.a1_m * 1e3))
    return out


def _finite_strip(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    keep = np.isfinite(x) & np.isfinite(y)
    return np.column_stack([x[keep], y[keep]])


def response_plot_strips(p: PassAnalysis, sweeps: Sequence[SweepEnvelopes] = ()
                         ) -> list[tuple[str, object]]:
    """Static 2D plot of a pass: measured and model envelopes against omega, the
    steady state, the natural frequencies, a legend. Returns (sub-path, archetype).

    x is omega (rad/s); y is a1 (mm) scaled to ``PLOT_ASPECT`` of the omega
    span and flipped (the view's y points down).
    """
    measured = _measured(p, sweeps)
    model = [(s.direction, s.omega_rad_s, s.simulated_a1_m * 1e3) for s in sweeps] \
        if _has_k1(p) else []
    fc = p.result.fitted_curve if _has_k1(p) else None
    lines = measured + model + ([("steady", fc.omega_rad_s, fc.a1_m * 1e3)] if fc else [])
    if not lines:
        return []
    w = np.concatenate([x for _, x, _ in lines])
    a = np.concatenate([y for _, _, y in lines])
    w_lo, w_hi = float(np.nanmin(w)), float(np.nanmax(w))
    a_hi = float(np.nanmax(a[np.isfinite(a)], initial=0.0)) or 1.0
    if not np.isfinite(w_lo) or w_hi <= w_lo:
        return []
    s = PLOT_ASPECT * (w_hi - w_lo) / a_hi
    r = (w_hi - w_lo) / 500  # line radius in plot units: thin but visible
    out: list[tuple[str, object]] = []
    # a thin model line drawn over a broad measured one: where they agree both show
    for d, x, y in measured:
        out.append((f"measured_{d}", rr.LineStrips2D([_finite_strip(x, -y * s)],
                                                      colors=[MEASURED_RGB.get(d, (0, 0, 0))],
                                                      radii=2.2 * r, draw_order=10.0)))
    for d, x, y in model:
        out.append((f"model_{d}", rr.LineStrips2D([_finite_strip(x, -y * s)],
                                                   colors=[MODEL_RGB.get(d, (0, 0, 0))],
                                                   radii=0.8 * r, draw_order=20.0)))
    if fc is not None:
        out.append(("steady_state", rr.LineStrips2D([_finite_strip(fc.omega_rad_s,
                                                                   -fc.a1_m * 1e3 * s)],
                                                    colors=[STEADY_RGB], radii=0.6 * r)))
    out += _natural(p, w_lo, w_hi, a_hi, s, r)
    out.append(_legend(p, bool(model), fc is not None, w_lo, w_hi, a_hi, s))
    # ticks in Hz, as the tables give the vibrator's frequency
    f_ticks = ticks(w_lo / TWO_PI, w_hi / TWO_PI, n=4)
    out += plot_axes(w_lo, w_hi, a_hi, s, "Hz", "mm", x_ticks=TWO_PI * f_ticks,
                     x_labels=[f"{f:g}" for f in f_ticks[:-1]] + [f"{f:g} Hz"
                                                                  for f in f_ticks[-1:]])
    return out


def _natural(p: PassAnalysis, w_lo, w_hi, a_hi, s, r) -> list[tuple[str, object]]:
    """Natural frequencies as dotted-purple lines, each named in its own row above the
    plot (f_n1 and f_n2 lie a few rad/s apart: side by side their names would overlap)."""
    if not _has_k1(p):
        return []
    marks, points, labels = [], [], []
    for j in (1, 2, 3):
        wn = number(p.result.row.get(f"omega_n{j}_rad_s"))
        if math.isfinite(wn) and w_lo <= wn <= w_hi:
            top = -a_hi * s * (1.1 + 0.16 * j)
            marks.append([(wn, 0.0), (wn, top)])
            points.append((wn, top))
            labels.append(f"f_n{j} = {wn / TWO_PI:.1f} Hz ({wn:.1f} rad/s)")
    if not marks:
        return []
    return [("natural_frequencies", rr.LineStrips2D(marks, colors=[NATURAL_RGB], radii=0.5 * r)),
            ("natural_frequency_labels", rr.Points2D(points, labels=labels, colors=[NATURAL_RGB],
                                                     radii=1.5 * r))]


def _legend(p: PassAnalysis, model: bool, steady: bool, w_lo, w_hi, a_hi, s):
    """A legend column under the plot's axis: a dot of each line's colour and its name
    (on the plot, a centred label would sit on the curves and run past the edge)."""
    k1 = number(p.result.row.get("k1_n_per_m"))
    entries = [((30, 30, 30), f"pass {p.result.pass_no}: {p.result.status}, "
                + (f"k1 = {k1 / 1e6:.1f} MN/m" if _has_k1(p) else "no k1, no model")),
               (MEASURED_RGB["run_up"], "light blue: run-up measured"),
               (MEASURED_RGB["run_down"], "light orange: run-down measured")]
    if model:
        entries += [(MODEL_RGB["run_up"], "dark blue: run-up model (fitted)"),
                    (MODEL_RGB["run_down"], "dark orange: run-down model (fitted)")]
    if steady:
        entries.append((STEADY_RGB, "grey: steady state at k1 (not fitted)"))
    x = w_lo + 0.5 * (w_hi - w_lo)
    pts = [(x, a_hi * s * (0.22 + 0.15 * i)) for i in range(len(entries) + 1)]
    # one transparent point past the last row: the view's bounds fit points, not text
    return ("legend", rr.Points2D(pts, labels=[t for _, t in entries] + [""],
                                  colors=[(*c, 255) for c, _ in entries] + [(0, 0, 0, 0)],
                                  radii=(w_hi - w_lo) / 250))


def response_series(p: PassAnalysis, sweeps: Sequence[SweepEnvelopes]):
    """Per sweep: times, measured a1 (mm) and the model's envelope a1 (mm) at them."""
    out = []
    model = {s.direction: s for s in sweeps} if _has_k1(p) else {}
    for c in p.curves:
        s = model.get(c.direction)
        if s is not None and s.measured_a1_m is not None:
            out.append((s.t_s, s.measured_a1_m * 1e3, s.simulated_a1_m * 1e3))
        elif s is not None:
            out.append((c.t_s, c.a1_m * 1e3, np.interp(c.t_s, s.t_s, s.simulated_a1_m * 1e3)))
        else:
            out.append((c.t_s, c.a1_m * 1e3, np.full(c.t_s.size, np.nan)))
    return out


def _shown(row, key: str, scale: float, digits: int) -> float:
    v = number(row.get(key))
    return round(v * scale, digits) if math.isfinite(v) else math.nan


def pass_columns(passes: Sequence[PassAnalysis]):
    """The passes' table values as queryable columns, one row per pass, in the
    table's units (N/m, s, rad/s) and in the report's (MN/m, Hz, rounded as
    it shows them): for ``send_columns`` at each pass's start."""
    cols: dict[str, list] = {"pass": [int(p.result.pass_no) for p in passes],
                             "status": [str(p.result.status) for p in passes]}
    for key in ("k1", "k1_low", "k1_high"):
        cols[f"{key}_mn_per_m"] = [_shown(p.result.row, f"{key}_n_per_m", 1e-6, 2)
                                   for p in passes]
    cols["f_op_hz"] = [_shown(p.result.row, "omega_op_rad_s", 1 / TWO_PI, 1) for p in passes]
    cols["f_n3_hz"] = [_shown(p.result.row, "omega_n3_rad_s", 1 / TWO_PI, 1) for p in passes]
    for key in ("k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m", "k1_rel_std_pass",
                "k1_rel_std_shared", "k1_contact_n_per_m", "liftoff_fraction",
                "liftoff_fraction_sweep", "t_start_s", "t_end_s", "omega_op_rad_s",
                "omega_n3_rad_s"):
        cols[key] = [float(number(p.result.row.get(key))) for p in passes]
    cols["operating_mode"] = [str(p.result.row.get("operating_mode") or "") for p in passes]
    cols["message"] = [in_mn_per_m(str(p.result.message or "")) for p in passes]
    cols["warnings"] = [in_mn_per_m(str(p.result.row.get("warnings") or "")) for p in passes]
    return rr.AnyValues.columns(**cols)

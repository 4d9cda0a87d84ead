"""The soil's damping law in a pass's row: the bracket without the phase
pulse, the law measured with it (:mod:`.damping_law`).

Columns: ``damping_law`` (``viscous``, the law taken where none is measured,
its interval reaching the loss factor's ``k1``; or the law the pulse measured:
``viscous``, ``loss_factor`` or ``exponent``), ``damping_law_n`` and
``damping_law_n_std`` (the measured exponent of ``c1 ~ omega^-n`` and its
1-sigma; NaN when not measured). ``c1_ns_per_m`` is ``c1`` at the operating
speed under the pass's law.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .damping_law import LAW_ALTERNATIVE_N, LawFit, c1_at, one_sided
from .track import Z95
from .track_points import track_points
from .types import PassResult

#: Law selection, in standard deviations of the measured exponent: a law is
#: taken where ``n`` lies within this of its exponent (0 or 1) and beyond it
#: of the other; else the fitted exponent stands.
LAW_Z = 2.0
LAW_COLUMNS = ("damping_law", "damping_law_n", "damping_law_n_std")


def law_widened(fit, k: float, lo: float, hi: float):
    """``(lo, hi, fit)``: the interval reaching the ``k1`` the sweep gives
    under a frequency-independent loss factor, and the fit holding the
    interval before (for a law measured later)."""
    alt = fit.law_alt
    if not alt:
        return lo, hi, fit
    fit = replace(fit, law_alt={**alt, "interval0": (k, lo, hi)})
    lo2, hi2 = one_sided(k, lo, hi, k * alt["k1"] / fit.k1_n_per_m)
    return float(lo2), float(hi2), fit


def with_law_points(result: PassResult, orders, excitation, window, indicators) -> PassResult:
    """A pass holding pulse track points also holds its sweeps' frames."""
    pts = result.track_points
    if pts is None or not pts.phase_absolute:
        return result
    got = (track_points(orders, excitation, seg, indicators)
           for seg in (window.run_up, window.run_down) if seg is not None)
    return replace(result, law_points=tuple(p for p in got if p is not None))


def law_name(law: LawFit) -> tuple[str, float]:
    """The law the measured exponent selects and the exponent it stands on."""
    near = {name: abs(law.n - n) / max(law.n_std, 1e-9) <= LAW_Z
            for name, n in (("viscous", 0.0), ("loss_factor", LAW_ALTERNATIVE_N))}
    if near["viscous"] and not near["loss_factor"]:
        return "viscous", 0.0
    if near["loss_factor"] and not near["viscous"]:
        return "loss_factor", LAW_ALTERNATIVE_N
    return "exponent", float(law.n)


def _lerp(a: float, b: float, f: float) -> float:
    """``a`` to ``b`` in logs, at fraction ``f``."""
    return math.exp(math.log(a) + f * (math.log(b) - math.log(a)))


def apply_law(result: PassResult, law: LawFit, omega_op: float) -> PassResult:
    """A sound sweep pass at the measured law: its ``k1`` (and ends), interval,
    ``c1`` at the operating speed and the track's basis. First order between
    the viscous fit and the loss factor's: ``log k1`` linear in ``n``, the
    exponent's 1-sigma carried by the shift."""
    basis = result.track_basis
    alt = basis.law_alt if basis is not None else {}
    if not alt or "interval0" not in alt:
        return result
    name, n = law_name(law)
    f = n / alt["n"]
    k0, lo0, hi0 = alt["interval0"]
    s = math.log(alt["k1"] / basis.k1_ref_n_per_m)
    extra = Z95 * (law.n_std if name == "exponent" else 0.0) * abs(s) / alt["n"]
    grow = lambda u: math.hypot(u, extra)  # noqa: E731
    k = k0 * math.exp(f * s)
    row = dict(result.row)
    row.update(k1_n_per_m=k, k1_low_n_per_m=k * math.exp(-grow(math.log(k0 / lo0))),
               k1_high_n_per_m=k * math.exp(grow(math.log(hi0 / k0))),
               damping_law=name, damping_law_n=law.n, damping_law_n_std=law.n_std)
    for end in ("up", "down"):
        for col in (f"k1_{end}_n_per_m", f"k1_{end}_low_n_per_m", f"k1_{end}_high_n_per_m"):
            row[col] = float(row.get(col, math.nan)) * math.exp(f * s)
    c_ref = _lerp(basis.c1_ns_per_m, alt["c1"], f)
    w_ref = basis.omega_ref_rad_s + f * (alt["omega_ref"] - basis.omega_ref_rad_s)
    if np.isfinite(omega_op):
        row["c1_ns_per_m"] = float(c1_at(c_ref, omega_op, w_ref, n))
    new = replace(basis, c1_ns_per_m=c_ref, scale=_lerp(basis.scale, alt["scale"], f),
                  omega_ref_rad_s=w_ref, law_n=n, law_measured=True,
                  k1_ref_n_per_m=basis.k1_ref_n_per_m * math.exp(f * s))
    return replace(result, row=row, track_basis=new)

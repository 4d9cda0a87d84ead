"""The soil's damping law in a pass's row (:mod:`.damping_law`).

Columns: ``damping_law`` (``viscous`` or ``loss_factor`` where the data
decided it, ``either`` where they cannot tell) and ``k1_loss_factor_n_per_m``
(the sweeps refitted under a frequency-independent loss factor). Where the
law is ``either``, ``k1`` is the viscous fit's (the definition the field's
meters use) and its interval reaches the loss factor's. The sweeps' amplitudes
decide it where the other law's refit misfits them clearly; the phase pulse
decides it where a dashpot would need a pulse stamped early
(:func:`.damping_law.delay_posterior`). ``c1_ns_per_m`` is the dashpot that
gives the soil's damping force at the operating speed.
"""

from __future__ import annotations

import math
from dataclasses import replace

from ..results.fit import PassResult
from .damping_law import bracketed, law_c1, law_k1, law_verdict

__all__ = ["c1_at_op", "under_law", "with_pulse_law"]

_END_COLUMNS = tuple(f"k1_{end}_{c}" for end in ("up", "down")
                     for c in ("n_per_m", "low_n_per_m", "high_n_per_m"))


def _moved(row: dict, factor: float) -> None:
    """The sweep ends, fitted viscous, moved to the loss factor's reading."""
    for col in _END_COLUMNS:
        row[col] = float(row.get(col, math.nan)) * factor


def under_law(row: dict, machine, fit, interval, omega_op: float):
    """The pass's ``(k1, low, high)`` under the soil's damping law as far as
    its sweeps tell it (:func:`.damping_law.law_verdict`): the loss factor's
    refit where they reject the dashpot, the viscous fit where they reject the
    loss factor, else the viscous fit reaching the loss factor's ``k1``
    (without a refit, the steady amplitude's reading :func:`.damping_law.law_k1`).
    The row gets ``damping_law`` and ``k1_loss_factor_n_per_m``."""
    k, lo, hi = interval
    law = law_verdict(fit.law_alt)
    k_loss = fit.law_alt["k1"] if fit.law_alt else law_k1(machine, k, fit.c1_ns_per_m, omega_op)
    row.update(damping_law=law or "either", k1_loss_factor_n_per_m=k_loss)
    if law == "loss_factor":
        f = k_loss / k
        _moved(row, f)
        return k_loss, lo * f, hi * f
    if law == "viscous":
        return k, lo, hi
    return (k, *bracketed(k, lo, hi, k_loss))


def c1_at_op(fit, row: dict, omega_op: float) -> float:
    """The dashpot of the soil's damping force at the operating speed (N s/m):
    the viscous fit's ``c1``, or the loss factor's at ``omega_op``."""
    if row.get("damping_law") == "loss_factor" and fit.law_alt:
        alt = fit.law_alt
        return float(law_c1(alt["c1"], omega_op, alt["omega_ref"], 1.0))
    return float(fit.c1_ns_per_m)


def with_pulse_law(result: PassResult) -> PassResult:
    """A sound sweep pass whose law its sweeps left open, read under the loss
    factor: the recording's phase pulse excluded the dashpot. ``k1`` and its
    interval (the viscous one, moved) and the track's basis become the loss
    factor refit's; unchanged where there is no such refit."""
    basis = result.track_basis
    row = dict(result.row)
    if basis is None or basis.law != "either" or basis.law_alt is None \
            or row.get("damping_law") != "either":
        return result
    c1, scale, w_ref, n = basis.law_alt
    k, k_loss = float(row["k1_n_per_m"]), float(row["k1_loss_factor_n_per_m"])
    f = k_loss / k
    lo, hi = float(row["k1_low_n_per_m"]), float(row["k1_high_n_per_m"])
    # the interval reached down to k_loss (bracketed): its viscous ends, moved
    lo = lo / min(f, 1.0) * f
    hi = hi / max(f, 1.0) * f
    _moved(row, f)
    omega_op = float(row.get("omega_op_rad_s", math.nan))
    row.update(k1_n_per_m=k_loss, k1_low_n_per_m=lo, k1_high_n_per_m=hi,
               damping_law="loss_factor",
               c1_ns_per_m=float(law_c1(c1, omega_op, w_ref, n)) if math.isfinite(omega_op)
               else row.get("c1_ns_per_m", math.nan))
    new = replace(basis, c1_ns_per_m=c1, scale=scale, k1_ref_n_per_m=k_loss, law="loss_factor",
                  law_n=n, omega_ref_rad_s=w_ref, law_alt=None)
    return replace(result, row=row, track_basis=new)

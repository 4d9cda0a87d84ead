"""A pass that lost contact: ``k1`` through the contact loss from the
unilateral-contact model (:mod:`.contactfit`), where that model and the data
determine it; ``r`` is the pass's row under construction (:class:`.passfit._Row`)."""

from __future__ import annotations

import math

import numpy as np

from pipeline.model.priors import widened_high
from pipeline.model.tolerances import scale_tolerance, static_load_tolerance

from .amplitude import INFERRED
from .contact import MAX_CONTACT_K1_RMV, NO_CONTACT_K1_MODES
from .contactfit import fit_k1_contact, lifted_window
from .readings import contact_force_amplitude_n

__all__ = ["contact_k1"]


def contact_k1(r, machine, arrays, indicators, fit, contact_op) -> None:
    """``k1_contact_*`` from the unilateral-contact model over the longest
    lift-off stretch (:mod:`.contactfit`), with the contact force amplitude
    at its value; none in the modes of :data:`NO_CONTACT_K1_MODES`."""
    contact, op = contact_op
    if r.setting is not None and r.setting.evidence == INFERRED:
        # a sweep the drum left the soil in cannot say which setting drove it
        r.warn("the amplitude setting is not logged and a sweep with contact loss cannot "
               "tell which declared setting drove it: no k1 through the contact loss")
        r.row["m0r_kgm"], r.row["m0r_evidence"] = math.nan, ""
        return
    window = lifted_window(np.asarray(indicators.t_s), np.asarray(indicators.liftoff, bool))
    if window is None or not fit.converged:
        return
    rmv = contact.rmv_lifted
    if contact.mode in NO_CONTACT_K1_MODES or rmv >= MAX_CONTACT_K1_RMV:
        what = NO_CONTACT_K1_MODES.get(contact.mode, f"toward double jump (RMV {rmv:.0f} in "
                                                     "the lifted frames)")
        r.warn(f"{what}: the contact model does not determine k1 (the drum does not land "
               "every cycle alike; rocking about the travel axis, were it the cause, is not "
               "observable with one drum sensor)")
        return
    t, acc, valid, theta, omega, domega = arrays
    cf = fit_k1_contact(machine, t, acc, valid, theta, omega, domega, window, fit.k1_n_per_m,
                        fit.zeta1, 1.0, scale_tolerance(machine), fit.budget.get("machine", 0.0),
                        static_load_tolerance(machine))
    if cf is None:
        r.warn("the unilateral-contact model does not determine k1 through the contact loss")
        return
    r.row.update(k1_contact_n_per_m=cf.k1_n_per_m, k1_contact_low_n_per_m=cf.k1_low_n_per_m,
                 k1_contact_high_n_per_m=widened_high(cf.k1_n_per_m, cf.k1_high_n_per_m,
                                                      machine))
    if op is not None:
        c1 = 2.0 * cf.zeta1 * np.sqrt(cf.k1_n_per_m * machine.m1_kg)
        r.row["contact_force_amplitude_n"] = contact_force_amplitude_n(
            machine, cf.k1_n_per_m, c1, op.omega_op_rad_s, op.a1_op_m)

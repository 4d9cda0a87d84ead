"""Operating advice at a pass's operating point, in the operator's units.

The paper's rules (section 4): run post-resonant, ``omega_op >= 1.5 omega_n3``
with ``2 omega_n3`` recommended; ``omega_n1``, ``omega_n2`` within 10-60 rad/s;
chassis isolation of at least 95 %. Two more keep the advice safe:

- never a speed at which the model predicts lift-off: the eccentric force
  grows with the speed squared, and on stiff soil ``2 omega_n3`` can ask for
  a force several times the static drum load (the dynamic soil force of the
  linear model at the speed must stay below the static load, the onset of
  partial uplift);
- never a higher speed for a drum that already lifts off, and never beyond
  the machine file's ``rpm_max``.

Operators set frequency in Hz or vibrations per minute (vpm, the eccentric's
rpm); both stand beside rad/s.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.model import Machine, design_check

from .readings import dynamic_soil_force_n, k1_kb_n_per_m


def hz_vpm(omega_rad_s: float) -> str:
    """``42.0 Hz (2521 vpm)`` for a frequency in rad/s."""
    f = omega_rad_s / (2.0 * math.pi)
    return f"{f:.1f} Hz ({60.0 * f:.0f} vpm)"


def highest_contact_speed(machine: Machine, k1: float, c1: float, w_lo: float,
                          w_hi: float) -> float:
    """Highest frequency in ``[w_lo, w_hi]`` (rad/s) at which the model's dynamic
    soil force stays within the static drum load; NaN if none."""
    if not (np.isfinite(w_lo) and np.isfinite(w_hi) and w_hi > 0):
        return float("nan")
    grid = np.linspace(max(w_lo, 1.0), max(w_hi, w_lo), 60)
    ok = [w for w in grid if dynamic_soil_force_n(machine, k1, c1, float(w))
          <= machine.static_drum_load_n]
    return float(max(ok)) if ok else float("nan")


def operating_advice(machine: Machine, k1: float, c1: float, op, lifting: bool) -> dict:
    """Advice columns for the row: ratios, recommended speed and the text.

    Parameters
    ----------
    machine : Machine
    k1, c1 : float
        Fitted soil stiffness (N/m) and damping (N s/m).
    op : pipeline.fit.readings.OperatingPoint
    lifting : bool
        The drum lifts off already (measured, or predicted at ``omega_op``).
    """
    w_op = op.omega_op_rad_s
    chk = design_check(machine, k1, w_op, c1)
    wn3 = chk.omega_n_rad_s[2]
    cap = chk.recommended_omega_op_rad_s
    if np.isfinite(machine.rpm_max):
        cap = min(cap, machine.rpm_max * 2.0 * math.pi / 60.0)
    safe = highest_contact_speed(machine, k1, c1, w_op, cap) if cap > w_op else w_op
    parts = [f"running at {hz_vpm(w_op)}, {chk.operating_ratio:.2f} x the drum-soil resonance "
             f"({hz_vpm(wn3)})"]
    rec = float("nan")
    if lifting:
        parts.append("the drum lifts off: do not raise the speed; lower the amplitude "
                     "(eccentric moment) instead")
    elif not chk.post_resonance_ok:
        if np.isfinite(safe) and safe > w_op * 1.01:
            rec = safe
            why = ("2 x the resonance" if math.isclose(safe, chk.recommended_omega_op_rad_s,
                                                       rel_tol=1e-3) else
                   "the highest speed without lift-off or beyond rpm_max")
            parts.append(f"below 1.5 x the resonance: raise the vibrator to {hz_vpm(rec)} "
                         f"({why})")
        else:
            cap_txt = " within rpm_max" if np.isfinite(machine.rpm_max) else ""
            parts.append("below 1.5 x the resonance, and no higher speed keeps the drum on the "
                         f"soil{cap_txt}: lower the amplitude instead")
    elif not chk.recommended_ok:
        if np.isfinite(safe) and safe > w_op * 1.01:
            rec = safe
            parts.append(f"post-resonant; {hz_vpm(rec)} would come closer to the recommended "
                         "2 x the resonance")
        else:
            parts.append("post-resonant; a higher speed would lift the drum off or exceed "
                         "rpm_max")
    else:
        parts.append("post-resonant as advised")
    iso = op.isolation_pct
    if np.isfinite(iso) and iso < 95.0:
        parts.append(f"chassis isolation {iso:.1f} % is below 95 %")
    if not chk.low_modes_in_band:
        wn = chk.omega_n_rad_s
        parts.append(f"omega_n1, omega_n2 = {wn[0]:.1f}, {wn[1]:.1f} rad/s lie outside "
                     "10-60 rad/s")
    return {
        "operating_ratio": chk.operating_ratio,
        "recommended_rpm": rec * 60.0 / (2.0 * math.pi) if np.isfinite(rec) else math.nan,
        "post_resonance_ok": chk.post_resonance_ok,
        "low_modes_in_band": chk.low_modes_in_band,
        "k1_kb_n_per_m": k1_kb_n_per_m(machine, w_op, op.a1_op_m, k1, c1),
        "isolation_ok": bool(iso >= 95.0) if np.isfinite(iso) else math.nan,
        "advice": "; ".join(parts),
    }

"""Measured response curves: order-1 displacement amplitudes against speed."""

from __future__ import annotations

import numpy as np

from ..recording import PassWindow
from ..results.spectral import ResponseCurve
from ..results.tracking import ChassisMotion, Excitation


def _abs_or_none(x: np.ndarray | None, sel: np.ndarray) -> np.ndarray | None:
    return None if x is None else np.abs(x[sel])


def response_curves(
    window: PassWindow, excitation: Excitation, chassis: ChassisMotion
) -> list[ResponseCurve]:
    """Drum, chassis-heave and pitch amplitudes against ``omega``, per sweep.

    Parameters
    ----------
    window : PassWindow
        Its ``run_up`` and ``run_down`` sub-windows select the frames; a
        missing sub-window gives no curve.
    excitation : Excitation
        Speed and its 1-sigma, carried along with each point.
    chassis : ChassisMotion
        Complex order-1 displacements (m, rad).

    Returns
    -------
    list of ResponseCurve
        ``run_up`` first, then ``run_down``; frames where vibration is off,
        the input was invalid or the drum amplitude is NaN are left out.
        Points stay in time order (not sorted by ``omega``): a sweep's history
        matters for fast sweeps.
    """
    t = chassis.t_s
    if t.shape == excitation.t_s.shape and np.array_equal(t, excitation.t_s):
        w, ws = excitation.omega_rad_s, excitation.omega_std_rad_s
        on = excitation.vibrating
    else:
        w = excitation.omega_at(t)
        ws = np.interp(t, excitation.t_s, excitation.omega_std_rad_s)
        on = np.interp(t, excitation.t_s, excitation.vibrating.astype(float)) > 0.999
    ok = on & np.isfinite(chassis.x1_m) & (w > 0)
    if chassis.valid is not None:
        ok &= chassis.valid
    out = []
    for direction, sub in (("run_up", window.run_up), ("run_down", window.run_down)):
        if sub is None:
            continue
        sel = ok & (t >= sub[0]) & (t < sub[1])
        out.append(ResponseCurve(direction, t[sel], w[sel], ws[sel], np.abs(chassis.x1_m[sel]),
                                 _abs_or_none(chassis.x_m, sel),
                                 _abs_or_none(chassis.phi_rad, sel)))
    return out

"""Displacement amplitudes from order amplitudes: drum, chassis heave and pitch.

An order-``k`` acceleration amplitude ``A`` of a harmonic at ``k omega``
belongs to the displacement ``A / (-(k omega)^2)``: division per order, never a
double integration of the raw signal (which would turn the sensors' bias and
low-frequency noise into drift). The chassis is rigid between its two frame
sensors: ``u2 = x - a phi``, ``u3 = x + b phi``, hence
``x = (b u2 + a u3) / (a + b)`` and ``phi = (u3 - u2) / (a + b)``.
"""

from __future__ import annotations

import numpy as np

from ..results.tracking import ChassisMotion, Excitation, OrderAmplitudes


def _omega_at(orders: OrderAmplitudes, excitation: Excitation) -> np.ndarray:
    if orders.t_s.shape == excitation.t_s.shape and np.array_equal(orders.t_s, excitation.t_s):
        w = excitation.omega_rad_s.astype(float)
        on = excitation.vibrating
    else:
        w = excitation.omega_at(orders.t_s)
        on = np.interp(orders.t_s, excitation.t_s, excitation.vibrating.astype(float)) > 0.999
    return np.where(on & (w > 0), w, np.nan)


def displacement_orders(
    accel_mps2: np.ndarray | None, orders: tuple[float, ...], omega_rad_s: np.ndarray
) -> np.ndarray | None:
    """Complex displacement amplitudes (m) per order: ``A_k / (-(k omega)^2)``.

    Parameters
    ----------
    accel_mps2 : ndarray (n, n_orders) or None
        Complex acceleration order amplitudes (m/s^2).
    orders : tuple of float
    omega_rad_s : ndarray (n,)
        Excitation speed (rad/s); NaN where unknown.
    """
    if accel_mps2 is None:
        return None
    k = np.asarray(orders, dtype=float)[None, :]
    with np.errstate(invalid="ignore"):
        return accel_mps2 / (-((k * omega_rad_s[:, None]) ** 2))


def chassis_motion(orders: OrderAmplitudes, excitation: Excitation, machine) -> ChassisMotion:
    """Order-1 drum heave, chassis heave at C and pitch over a pass.

    Parameters
    ----------
    orders : OrderAmplitudes
    excitation : Excitation
    machine : pipeline.model.Machine or None
        Supplies the sensor distances ``a_m``, ``b_m`` (m); without it only the
        drum heave is given.

    Returns
    -------
    ChassisMotion
        Complex amplitudes under the convention ``u(t) = Im(U exp(i theta))``;
        ``x_m`` and ``phi_rad`` are None unless both frame sensors and the
        machine's geometry exist.
    """
    w = _omega_at(orders, excitation)
    j = orders.order_index(1.0)
    one = (1.0,)

    def disp(acc):
        d = displacement_orders(None if acc is None else acc[:, j:j + 1], one, w)
        return None if d is None else d[:, 0]

    x1 = disp(orders.drum_mps2)
    u2, u3 = disp(orders.front_mps2), disp(orders.rear_mps2)
    x = phi = None
    if u2 is not None and u3 is not None and machine is not None:
        a, b = float(machine.a_m), float(machine.b_m)
        x = (b * u2 + a * u3) / (a + b)
        phi = (u3 - u2) / (a + b)
    return ChassisMotion(orders.t_s, x1, x, phi, orders.valid.copy(), w)

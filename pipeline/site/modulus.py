"""The soil modulus from ``k1``: a rigid cylinder's line contact on an elastic half-space.

Lundberg's formula for the approach ``delta`` of a cylinder of length ``L``
(the drum width) pressed by ``F`` into an elastic half-space of plane-strain
modulus ``E* = E / (1 - nu^2)``::

    delta = 2 F / (pi E* L) * (C_s + ln(L / b)),   C_s = 1.8864
    b = sqrt(4 F R / (pi E* L))                     (Hertz half-width, drum radius R)

Its secant stiffness is ``F / delta``; its tangent stiffness, ``dF/ddelta``
(``b`` grows as ``sqrt(F)``), has ``C_t = C_s - 1/2 = 1.3864``. The drum's
``k1`` is the slope of the soil force against the drum's motion about its
static seat, so it is taken as the *tangent* stiffness, at the cycle's peak
contact force ``F = F_static + F_dynamic``:

- ``F_static = g (m1 + m b / (a + b))``: the drum and the chassis's share of
  its weight (the chassis ``m = m2 - m23 / b`` at C, the traction group on the
  tyres);
- ``F_dynamic = |k1 + i omega c1| a1``: the soil force amplitude of the pass.

Solving ``k1 = pi E* L / (2 (C_t + ln(L / b)))`` for ``E*`` (``b`` depends on
it) is a fixed point in ``ln E*`` that contracts by about ``1 / (2 (C_t +
ln(L/b)))`` per step. ``E* `` does not depend on ``nu``; ``E = (1 - nu^2) E*``.

The 95 % interval (log-normal) combines, in quadrature: the ``k1`` interval;
the secant/tangent choice (the secant reading lies at the interval's upper
end: ``ln(E_sec / E_tan) / 1.96``); and :data:`FORMULA_TOL` for Lundberg's
approximation and the half-space idealisation of a layered soil.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.priors import Z95

#: Lundberg's constants beside ln(L/b): secant and tangent stiffness.
C_SECANT = 1.8864
C_TANGENT = 1.3864
#: Standard gravity (m/s²).
G_M_S2 = 9.80665
#: Default Poisson ratio of the soil (the lot file may give another).
DEFAULT_POISSON = 0.3
#: Relative standard uncertainty of the formula itself (log SD): contact models
#: differ by about 1 in the constant beside ln(L/b), about 25 % in E (docs/map_method.md).
FORMULA_TOL = 0.12
_ITERATIONS = 30


def static_load_n(m1_kg: float, m2_kg: float, m23_kgm: float, a_m: float, b_m: float) -> float:
    """The drum's static load (N): its mass and the chassis's share at C.

    Parameters
    ----------
    m1_kg, m2_kg, m23_kgm, a_m, b_m : float
        The contract's machine keys (``m23 = m' b``: the traction group ``m'``
        rests on the tyres).
    """
    chassis = m2_kg - (m23_kgm / b_m if b_m > 0 else 0.0)
    share = b_m / (a_m + b_m) if a_m + b_m > 0 else 0.0
    return G_M_S2 * (m1_kg + chassis * share)


def plane_modulus_pa(k1_n_per_m, force_n, width_m: float, radius_m: float,
                     constant: float = C_TANGENT) -> np.ndarray:
    """``E* = E / (1 - nu^2)`` (Pa) of the half-space whose line contact has ``k1``.

    Parameters
    ----------
    k1_n_per_m, force_n : array_like
        Contact stiffness (N/m) and contact force (N).
    width_m, radius_m : float
        Drum width ``L`` and radius ``R`` (m).
    constant : float
        :data:`C_TANGENT` (``k1`` as the tangent stiffness) or :data:`C_SECANT`.

    Returns
    -------
    ndarray
        NaN where an input is not finite and positive.
    """
    k = np.asarray(k1_n_per_m, float)
    f = np.broadcast_to(np.asarray(force_n, float), k.shape)
    ok = (k > 0) & (f > 0) & np.isfinite(k) & np.isfinite(f) & (width_m > 0) & (radius_m > 0)
    kk, ff = np.where(ok, k, 1.0), np.where(ok, f, 1.0)
    L = float(width_m)
    lead = 2.0 * kk / (math.pi * L)
    log_e = np.log(lead * (constant + 4.0))  # ln(L/b) ~ 4 for a roller
    for _ in range(_ITERATIONS):
        b = np.sqrt(4.0 * ff * float(radius_m) / (math.pi * L * np.exp(log_e)))
        log_e = np.log(lead * np.maximum(constant + np.log(L / b), 0.5))
    return np.where(ok, np.exp(log_e), np.nan)


def modulus_interval(k1, k1_low, k1_high, force_n, width_m: float, radius_m: float,
                     poisson=DEFAULT_POISSON) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The soil modulus ``E`` (Pa) and its 95 % interval from ``k1`` and its interval.

    Parameters
    ----------
    k1, k1_low, k1_high : array_like
        ``k1`` and its 95 % interval (N/m); NaN where missing.
    force_n : array_like
        Peak contact force (N).
    width_m, radius_m : float
        Drum width and radius (m).
    poisson : float or array_like
        The soil's Poisson ratio.

    Returns
    -------
    modulus, low, high : ndarray
        Pa; NaN without ``k1``.
    """
    k = np.asarray(k1, float)
    scale = 1.0 - np.square(np.asarray(poisson, float))
    e_tan = plane_modulus_pa(k, force_n, width_m, radius_m, C_TANGENT)
    e_sec = plane_modulus_pa(k, force_n, width_m, radius_m, C_SECANT)
    lo, hi = np.asarray(k1_low, float), np.asarray(k1_high, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        s_k = np.where((lo > 0) & (hi > lo), np.log(hi / lo) / (2 * Z95), 0.0)
        s_choice = np.log(e_sec / e_tan) / Z95
    s = np.sqrt(s_k ** 2 + s_choice ** 2 + FORMULA_TOL ** 2)
    mid = scale * e_tan
    return mid, mid * np.exp(-Z95 * s), mid * np.exp(Z95 * s)


def contact_force_n(static_n: float, k1, c1, omega_rad_s, a1_mm) -> np.ndarray:
    """Peak contact force (N): the static load plus ``|k1 + i omega c1| a1``
    (``c1`` and ``a1`` taken as 0 where missing)."""
    k = np.asarray(k1, float)
    c = np.nan_to_num(np.asarray(c1, float))
    w = np.nan_to_num(np.asarray(omega_rad_s, float))
    a = np.nan_to_num(np.asarray(a1_mm, float)) * 1e-3
    return static_n + np.hypot(k, w * c) * a


def _num(mapping, key: str) -> float:
    try:
        v = float(mapping.get(key, math.nan))
    except (TypeError, ValueError):
        return math.nan
    return v


def machine_geometry(machine: dict | None) -> tuple[float, float, float] | None:
    """``(drum_width_m, drum_radius_m, static_load_n)`` of a machine mapping, or
    None when it lacks the drum's geometry."""
    if not machine:
        return None
    width, radius = _num(machine, "drum_width_m"), _num(machine, "drum_radius_m")
    if not (width > 0 and radius > 0):
        return None
    static = static_load_n(*(_num(machine, k) for k in ("m1_kg", "m2_kg", "m23_kgm", "a_m",
                                                         "b_m")))
    return (width, radius, static) if static > 0 else None


MODULUS_COLUMNS = ("modulus_mn_per_m2", "modulus_low_mn_per_m2", "modulus_high_mn_per_m2")


def pass_modulus(row: dict, machine: dict | None,
                 poisson: float = DEFAULT_POISSON) -> dict[str, float | None]:
    """The modulus columns (MN/m²) of one pass row, and the ``poisson_ratio`` used.

    Empty (None) without a ``k1`` or without the drum's geometry.
    """
    geo = machine_geometry(machine)
    out: dict[str, float | None] = dict.fromkeys(MODULUS_COLUMNS)
    out["poisson_ratio"] = float(poisson)
    k1 = _num(row, "k1_n_per_m")
    if geo is None or not k1 > 0:
        return out
    width, radius, static = geo
    force = contact_force_n(static, k1, _num(row, "c1_ns_per_m"), _num(row, "omega_op_rad_s"),
                            _num(row, "a1_op_mm"))
    vals = modulus_interval(k1, _num(row, "k1_low_n_per_m"), _num(row, "k1_high_n_per_m"),
                            force, width, radius, poisson)
    for name, v in zip(MODULUS_COLUMNS, vals, strict=True):
        v = float(v)
        out[name] = v / 1e6 if math.isfinite(v) else None
    return out

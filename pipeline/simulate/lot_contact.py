"""The simulator's own contact law: a drum's ``k1`` on soil of modulus ``E``.

Independent of the pipeline's formula (:mod:`pipeline.site.modulus`), so that
the tests can judge it. The drum, a rigid cylinder of width ``L`` and radius
``R``, presses with ``F`` on an elastic half-space of plane-strain modulus
``E* = E / (1 - nu^2)``:

- across the drum, Hertz's semi-elliptical pressure of half-width
  ``b = sqrt(4 F R / (pi L E*))``, uniform along the drum;
- the surface settles by Boussinesq's point-load solution
  ``w = p dA / (pi E* r)``, integrated over the strip (along the drum in
  closed form, across it by Gauss-Chebyshev quadrature) and averaged along
  the drum's centre line: that mean is the drum's approach ``delta(F)``;
- ``k1`` is the tangent ``dF / d delta`` at the cycle's peak contact force,
  ``F = F_static + |k1 + i omega c1| a1``, with ``a1`` the drum's amplitude
  from the 3-DOF steady state (solved by fixed point: ``k1`` and ``a1`` depend
  on each other).
"""

from __future__ import annotations

import numpy as np

from ..model import Machine, steady_response
from .profiles import soil_damping_ns_per_m

#: Quadrature nodes across the drum (even: no node on the centre line's log singularity).
NODES = 400
_K = np.arange(1, NODES + 1)
_U = np.cos(_K * np.pi / (NODES + 1))
_W = np.pi / (NODES + 1) * np.sin(_K * np.pi / (NODES + 1)) ** 2  # weight sqrt(1 - u^2)


def approach_m(force_n, plane_modulus_pa, width_m: float, radius_m: float) -> np.ndarray:
    """The drum's mean approach (m) under ``force_n`` (N) on ``E*`` (Pa)."""
    f = np.asarray(force_n, float)[..., None]
    e = np.asarray(plane_modulus_pa, float)[..., None]
    L = float(width_m)
    b = np.sqrt(4.0 * f * radius_m / (np.pi * L * e))
    a = np.maximum(b * np.abs(_U), 1e-12)
    # the mean over the drum's length of the line integrals along it, in closed form
    mean = (2.0 / L) * (L * np.arcsinh(L / a) - np.sqrt(L * L + a * a) + a)
    integral = (mean * _W).sum(axis=-1)
    return (2.0 * f[..., 0] / (np.pi ** 2 * e[..., 0] * L)) * integral


def tangent_k1(force_n, plane_modulus_pa, width_m: float, radius_m: float) -> np.ndarray:
    """``dF / d delta`` (N/m) at ``force_n``, by a central difference of 0.2 %."""
    f = np.asarray(force_n, float)
    d = approach_m(f * 1.001, plane_modulus_pa, width_m, radius_m) - approach_m(
        f * 0.999, plane_modulus_pa, width_m, radius_m)
    return 0.002 * f / d


def drum_k1(machine: Machine, modulus_pa, poisson: float, omega_rad_s: float,
            zeta: float, iterations: int = 6) -> np.ndarray:
    """The drum's ``k1`` (N/m) on soil of modulus ``E`` (Pa) at ``omega_rad_s``.

    Parameters
    ----------
    machine : Machine
        With ``drum_width_m`` and ``drum_radius_m``.
    modulus_pa : array_like
        The soil's Young's modulus under the drum (its mean over the width).
    poisson : float
    omega_rad_s : float
        Excitation frequency.
    zeta : float
        Soil damping ratio (``c1 = 2 zeta sqrt(k1 m1)``).
    """
    e_star = np.asarray(modulus_pa, float) / (1.0 - poisson ** 2)
    ks = np.geomspace(2e6, 5e8, 60)  # the drum's amplitude over k1, interpolated
    amp = np.array([abs(complex(steady_response(
        machine, k, omega_rad_s, soil_damping_ns_per_m(k, zeta, machine.m1_kg)).x1_m[0]))
        for k in ks])
    dyn = amp * np.hypot(ks, omega_rad_s * 2 * zeta * np.sqrt(ks * machine.m1_kg))
    static = machine.static_drum_load_n
    k = tangent_k1(np.full(e_star.shape, static), e_star, machine.drum_width_m,
                   machine.drum_radius_m)
    for _ in range(iterations):
        force = static + np.interp(np.log(k), np.log(ks), dyn)
        k = tangent_k1(force, e_star, machine.drum_width_m, machine.drum_radius_m)
    return k

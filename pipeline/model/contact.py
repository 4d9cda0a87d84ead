"""The roller with unilateral drum-soil contact: the soil only pushes.

With ``x1`` measured up from the static equilibrium, the total contact force
is ``W - k1 x1 - c1 dx1/dt`` clipped at zero (``W`` the static drum load), so
the dynamic soil force on the drum is ``max(-k1 x1 - c1 dx1/dt, -W)``. The
equations are the corrected model's (:mod:`.matrices`), with that one force
made unilateral; they have no closed-form solution, so they are integrated by
classical RK4, here for many soil candidates at once (the fit's search over
``k1`` and ``c1`` runs every candidate in one pass of numpy operations).

The right-hand side is continuous but has a kink where contact switches, so
the error falls below fourth order near lift-off; at ``omega h = 0.08`` it
is well inside any measurement's noise (``tests/model/test_contact.py``).
"""

from __future__ import annotations

import numpy as np

from .machine import Machine


def unilateral_drum_accel(machine: Machine, k1_n_per_m: np.ndarray, c1_ns_per_m: np.ndarray,
                          force_half_n: np.ndarray, step_s: float, substeps: int,
                          z0: np.ndarray | None = None,
                          static_load_n: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Drum acceleration of ``B`` soil candidates under one drive, by RK4.

    Parameters
    ----------
    machine : Machine
    k1_n_per_m, c1_ns_per_m : ndarray (B,)
        Soil stiffness (N/m) and damping (N s/m) of each candidate.
    force_half_n : ndarray (2 n + 1,)
        Eccentric force (N) every half step; ``n`` a multiple of ``substeps``.
    step_s : float
        Integration step (s).
    substeps : int
        Steps per output sample.
    z0 : ndarray (B, 6) or (6,), optional
        ``[q, qdot]`` at the start; default at rest.
    static_load_n : ndarray (B,), optional
        Static drum load of each candidate (N), where the soil lets go;
        default the machine's (``Machine.static_drum_load_n``). The fit varies
        it to carry the masses' tolerances into its interval.

    Returns
    -------
    accel : ndarray (B, n / substeps + 1)
        Drum acceleration (m/s^2) at the output samples.
    lifted : ndarray (B, n / substeps + 1), bool
        No contact at the sample.
    """
    k1 = np.atleast_1d(np.asarray(k1_n_per_m, float))
    c1 = np.broadcast_to(np.asarray(c1_ns_per_m, float), k1.shape)
    f = np.asarray(force_half_n, float)
    n = (f.size - 1) // 2
    if f.size != 2 * n + 1 or n % substeps:
        raise ValueError(f"force_half_n has {f.size} samples: need 2 n + 1 with n a multiple "
                         f"of {substeps}")
    m = machine
    w_load = (m.static_drum_load_n if static_load_n is None else
              np.broadcast_to(np.asarray(static_load_n, float), k1.shape))
    k2, c2, k3, c3, a, b = (m.k2_n_per_m, m.c2_ns_per_m, m.k3_n_per_m, m.c3_ns_per_m,
                            m.a_m, m.b_m)
    det = m.m2_kg * m.m3_kgm2 - m.m23_kgm**2
    i22, i23, i33 = m.m3_kgm2 / det, -m.m23_kgm / det, m.m2_kg / det
    inv_m1 = 1.0 / m.m1_kg

    def rhs(z, force):
        x1, x, p, v1, vx, vp = z
        soil = np.minimum(k1 * x1 + c1 * v1, w_load)  # the soil cannot pull
        f2 = k2 * (x - a * p - x1) + c2 * (vx - a * vp - v1)
        f3 = k3 * (x + b * p) + c3 * (vx + b * vp)
        q1, q2 = -f2 - f3, a * f2 - b * f3
        return np.stack([v1, vx, vp, (force - soil + f2) * inv_m1, i22 * q1 + i23 * q2,
                         i23 * q1 + i33 * q2]), soil

    B = k1.size
    z = np.zeros((6, B)) if z0 is None else np.broadcast_to(np.asarray(z0, float).T,
                                                             (6, B)).copy()
    n_out = n // substeps + 1
    accel = np.empty((B, n_out))
    lifted = np.empty((B, n_out), bool)
    h = step_s
    for i in range(n + 1):
        if i % substeps == 0:
            dz, soil = rhs(z, f[2 * i])
            accel[:, i // substeps] = dz[3]
            lifted[:, i // substeps] = soil >= w_load
        if i == n:
            break
        s1, _ = rhs(z, f[2 * i])
        s2, _ = rhs(z + 0.5 * h * s1, f[2 * i + 1])
        s3, _ = rhs(z + 0.5 * h * s2, f[2 * i + 1])
        s4, _ = rhs(z + h * s3, f[2 * i + 2])
        z = z + (h / 6.0) * (s1 + 2.0 * (s2 + s3) + s4)
    return accel, lifted

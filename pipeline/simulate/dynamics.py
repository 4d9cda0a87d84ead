"""Time-domain response of the roller model to the eccentric force.

Two contact models of the drum on the soil:

- bilateral (linear, as the paper's model assumes): the soil spring ``k1`` and
  damper ``c1`` pull as well as push. Solved exactly at the sample instants by
  :func:`pipeline.model.linear_response` (modal first-order hold with the
  fourth-order smooth-force correction).
- unilateral: the soil only pushes. With ``x1`` measured up from the static
  equilibrium, the total contact force is ``W - k1 x1 - c1 dx1/dt`` clipped at
  zero, ``W`` the static drum load, so the dynamic soil force on the drum is
  ``max(-k1 x1 - c1 dx1/dt, -W)``. Integrated by classical RK4 at a fine step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Machine, linear_response, modal_state_space
from ..model.matrices import sensor_matrix


@dataclass(frozen=True)
class SegmentResponse:
    """Response at the output instants of one stretch of constant soil.

    Attributes
    ----------
    q, qdot, qddot : ndarray, shape (n, 3)
        ``[x1, x, phi]`` (m, m, rad) and their first and second derivatives.
    point_accel_mps2 : ndarray, shape (n, 3)
        Accelerations at the drum, front and rear sensor points (m/s^2).
    contact_force_n : ndarray, shape (n,)
        Total drum-soil contact force ``W - k1 x1 - c1 dx1/dt`` (N); in the
        bilateral model it may go negative (tension the real soil cannot carry).
    lifted_s : float
        Time with no contact, integrated over the fine steps (s); 0 when bilateral.
    first_lift_off_s : float or None
        Time of the first step without contact, from the segment's start (s).
    """

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    point_accel_mps2: np.ndarray
    contact_force_n: np.ndarray
    lifted_s: float = 0.0
    first_lift_off_s: float | None = None

    @property
    def state_end(self) -> np.ndarray:
        """``[q, qdot]`` at the last instant, to start the next segment from."""
        return np.concatenate([self.q[-1], self.qdot[-1]])


def linear_segment(
    machine: Machine,
    k1_n_per_m: float,
    c1_ns_per_m: float,
    force_n: np.ndarray,
    dt_s: float,
    z0: np.ndarray | None = None,
    static_load_n: float | None = None,
    decimate: int = 1,
) -> SegmentResponse:
    """Bilateral-contact response to a drum force sampled every ``dt_s``.

    Parameters
    ----------
    machine : Machine
    k1_n_per_m, c1_ns_per_m : float
        Soil stiffness (N/m) and damping (N s/m).
    force_n : ndarray, shape (n,)
        Eccentric force on the drum (N) at ``t = i dt_s``; smooth.
    dt_s : float
        Sample interval (s).
    z0 : ndarray, shape (6,), optional
        ``[q, qdot]`` at the first sample; default at rest.
    static_load_n : float, optional
        ``W`` for the contact-force record; default ``machine.static_drum_load_n``.
    decimate : int, optional
        Keep every ``decimate``-th instant (the first and the last kept): solve
        on a fine grid, return at the output rate. ``n - 1`` must be a multiple.

    Notes
    -----
    The hold's amplitude error for a sinusoid of ``omega`` is about
    ``(omega dt)^4 / 100``: 5e-5 at 264 rad/s and 1 kHz, 3e-6 at 2 kHz
    (tests/simulate/test_dynamics.py).
    """
    f = np.asarray(force_n, dtype=float)
    if (f.size - 1) % decimate:
        raise ValueError(f"{f.size} force samples: n - 1 must be a multiple of {decimate}")
    ss = modal_state_space(machine, k1_n_per_m, c1_ns_per_m)
    r = linear_response(ss, f, dt_s, z0=z0, smooth_force=True)
    w = machine.static_drum_load_n if static_load_n is None else float(static_load_n)
    sl = slice(None, None, decimate)
    q, qd = r.q[sl], r.qdot[sl]
    contact = w - k1_n_per_m * q[:, 0] - c1_ns_per_m * qd[:, 0]
    return SegmentResponse(q, qd, r.qddot[sl], r.point_accel_mps2[sl], contact)


def varying_linear_segment(
    machine: Machine,
    k1_n_per_m: np.ndarray,
    c1_ns_per_m: np.ndarray,
    piece_samples: int,
    force_n: np.ndarray,
    dt_s: float,
    z0: np.ndarray | None = None,
    static_load_n: float | None = None,
    decimate: int = 1,
) -> SegmentResponse:
    """Bilateral response on soil that changes along the segment, piece by piece.

    The output samples are cut into pieces of ``piece_samples`` (the last one
    shorter); on each the soil is constant (:func:`linear_segment`) and the
    physical state ``[q, qdot]`` carries over to the next: a change of soil
    changes the forces, never the state. A boundary sample belongs to the
    piece that starts there.

    Parameters
    ----------
    machine : Machine
    k1_n_per_m, c1_ns_per_m : ndarray, shape (n_pieces,)
        Soil stiffness (N/m) and damping (N s/m) of each piece.
    piece_samples : int
        Output samples per piece.
    force_n, dt_s, z0, static_load_n, decimate
        As for :func:`linear_segment`, on the whole segment.
    """
    f = np.asarray(force_n, dtype=float)
    n_out = (f.size - 1) // decimate + 1
    n_pieces = -(-(n_out - 1) // piece_samples)
    k1 = np.asarray(k1_n_per_m, dtype=float)
    c1 = np.asarray(c1_ns_per_m, dtype=float)
    if k1.shape != (n_pieces,) or c1.shape != (n_pieces,):
        raise ValueError(f"{n_out} output samples in pieces of {piece_samples} make "
                         f"{n_pieces} pieces; got {k1.shape} k1 and {c1.shape} c1 values")
    parts: list[SegmentResponse] = []
    z = z0
    for j in range(n_pieces):
        i0 = j * piece_samples
        i1 = min(i0 + piece_samples, n_out - 1)
        seg = linear_segment(machine, float(k1[j]), float(c1[j]),
                             f[i0 * decimate: i1 * decimate + 1], dt_s, z, static_load_n,
                             decimate)
        z = seg.state_end
        parts.append(seg)
    last = len(parts) - 1

    def join(name: str) -> np.ndarray:
        return np.concatenate([getattr(s, name)[:-1] if k < last else getattr(s, name)
                               for k, s in enumerate(parts)])

    return SegmentResponse(join("q"), join("qdot"), join("qddot"), join("point_accel_mps2"),
                           join("contact_force_n"))


def unilateral_segment(
    machine: Machine,
    k1_n_per_m: float,
    c1_ns_per_m: float,
    force_half_n: np.ndarray,
    step_s: float,
    substeps: int,
    z0: np.ndarray | None = None,
    static_load_n: float | None = None,
) -> SegmentResponse:
    """Unilateral-contact response by RK4, sampled every ``substeps`` steps.

    Parameters
    ----------
    machine : Machine
    k1_n_per_m, c1_ns_per_m : float or ndarray, shape (n_steps / substeps,)
        Soil stiffness (N/m) and damping (N s/m): one value, or one per output
        interval (constant over its RK4 steps) for soil that varies.
    force_half_n : ndarray, shape (2 n_steps + 1,)
        Eccentric force (N) every half step, ``t = i step_s / 2`` (RK4 evaluates
        the right-hand side at the half steps). ``n_steps`` must be a multiple
        of ``substeps``.
    step_s : float
        Integration step (s).
    substeps : int
        Steps per output sample; the output has ``n_steps / substeps + 1`` samples.
    z0 : ndarray, shape (6,), optional
        ``[q, qdot]`` at the start; default at rest.
    static_load_n : float, optional
        Static drum load ``W`` (N); default ``machine.static_drum_load_n``.

    Notes
    -----
    The right-hand side is continuous but has a kink at the contact switch, so
    the global error is below fourth order near lift-off; halving the step
    shows the convergence (tests/simulate/test_dynamics.py).
    """
    f = np.asarray(force_half_n, dtype=float)
    n_steps = (f.size - 1) // 2
    if f.size != 2 * n_steps + 1 or n_steps % substeps:
        raise ValueError(
            f"force_half_n has {f.size} samples: need 2 n + 1 with n a multiple of {substeps}")
    m = machine
    w_load = m.static_drum_load_n if static_load_n is None else float(static_load_n)
    k1_list, c1_list = _soil_schedule(k1_n_per_m, c1_ns_per_m, n_steps // substeps)
    varying = len(k1_list) > 1
    k1, c1 = k1_list[0], c1_list[0]
    k2, c2, k3, c3 = m.k2_n_per_m, m.c2_ns_per_m, m.k3_n_per_m, m.c3_ns_per_m
    a, b, inv_m1 = m.a_m, m.b_m, 1.0 / m.m1_kg
    det = m.m2_kg * m.m3_kgm2 - m.m23_kgm**2
    i22, i23, i33 = m.m3_kgm2 / det, -m.m23_kgm / det, m.m2_kg / det

    def rhs(x1, x, p, v1, vx, vp, force):
        # spring forces on the deformations v = A q (soil, mount, tyre)
        f1 = k1 * x1 + c1 * v1
        if f1 > w_load:  # soil cannot pull: the drum is in the air
            f1 = w_load
        f2 = k2 * (x - a * p - x1) + c2 * (vx - a * vp - v1)
        f3 = k3 * (x + b * p) + c3 * (vx + b * vp)
        q1, q2 = -f2 - f3, a * f2 - b * f3
        return (v1, vx, vp, (force - f1 + f2) * inv_m1, i22 * q1 + i23 * q2, i23 * q1 + i33 * q2)

    z = [0.0] * 6 if z0 is None else [float(v) for v in z0]
    fl = f.tolist()
    h, h2 = step_s, 0.5 * step_s
    n_out = n_steps // substeps + 1
    states = np.empty((n_out, 6))
    states[0] = z
    lifted_steps = 0
    first_lift = None
    x1, x, p, v1, vx, vp = z
    for i in range(n_steps):
        if varying:  # rhs reads k1 and c1 from this scope
            k1, c1 = k1_list[i // substeps], c1_list[i // substeps]
        fa, fm, fb = fl[2 * i], fl[2 * i + 1], fl[2 * i + 2]
        k_1 = rhs(x1, x, p, v1, vx, vp, fa)
        k_2 = rhs(x1 + h2 * k_1[0], x + h2 * k_1[1], p + h2 * k_1[2],
                  v1 + h2 * k_1[3], vx + h2 * k_1[4], vp + h2 * k_1[5], fm)
        k_3 = rhs(x1 + h2 * k_2[0], x + h2 * k_2[1], p + h2 * k_2[2],
                  v1 + h2 * k_2[3], vx + h2 * k_2[4], vp + h2 * k_2[5], fm)
        k_4 = rhs(x1 + h * k_3[0], x + h * k_3[1], p + h * k_3[2],
                  v1 + h * k_3[3], vx + h * k_3[4], vp + h * k_3[5], fb)
        s = h / 6.0
        x1 += s * (k_1[0] + 2.0 * (k_2[0] + k_3[0]) + k_4[0])
        x += s * (k_1[1] + 2.0 * (k_2[1] + k_3[1]) + k_4[1])
        p += s * (k_1[2] + 2.0 * (k_2[2] + k_3[2]) + k_4[2])
        v1 += s * (k_1[3] + 2.0 * (k_2[3] + k_3[3]) + k_4[3])
        vx += s * (k_1[4] + 2.0 * (k_2[4] + k_3[4]) + k_4[4])
        vp += s * (k_1[5] + 2.0 * (k_2[5] + k_3[5]) + k_4[5])
        if k1 * x1 + c1 * v1 > w_load:
            lifted_steps += 1
            if first_lift is None:
                first_lift = (i + 1) * h
        if (i + 1) % substeps == 0:
            states[(i + 1) // substeps] = (x1, x, p, v1, vx, vp)
    return _segment_response(machine, states, f[:: 2 * substeps], k1_list, c1_list, w_load,
                             lifted_steps * h, first_lift)


def _soil_schedule(k1_n_per_m, c1_ns_per_m, n_out: int) -> tuple[list, list]:
    """The soil's ``k1`` and ``c1`` per output interval (one value each when constant)."""
    if np.ndim(k1_n_per_m) == 0:
        return [float(k1_n_per_m)], [float(c1_ns_per_m)]
    k1_steps = np.asarray(k1_n_per_m, dtype=float)
    c1_steps = np.asarray(c1_ns_per_m, dtype=float)
    if k1_steps.shape != (n_out,) or c1_steps.shape != k1_steps.shape:
        raise ValueError(f"{n_out} output intervals: got {k1_steps.shape} "
                         f"k1 and {c1_steps.shape} c1 values")
    return k1_steps.tolist(), c1_steps.tolist()


def _segment_response(machine: Machine, states: np.ndarray, f_out: np.ndarray, k1_list: list,
                      c1_list: list, w_load: float, lifted_s: float,
                      first_lift: float | None) -> SegmentResponse:
    """Accelerations and soil force at the output samples of the integrated states."""
    m = machine
    a, b = m.a_m, m.b_m
    det = m.m2_kg * m.m3_kgm2 - m.m23_kgm**2
    i22, i23, i33 = m.m3_kgm2 / det, -m.m23_kgm / det, m.m2_kg / det
    q, qd = states[:, :3], states[:, 3:]
    # an output sample's soil is that of the interval starting there
    k1 = np.append(k1_list, k1_list[-1]) if len(k1_list) > 1 else k1_list[0]
    c1 = np.append(c1_list, c1_list[-1]) if len(c1_list) > 1 else c1_list[0]
    soil = np.minimum(k1 * q[:, 0] + c1 * qd[:, 0], w_load)
    f2 = m.k2_n_per_m * (q[:, 1] - a * q[:, 2] - q[:, 0]) \
        + m.c2_ns_per_m * (qd[:, 1] - a * qd[:, 2] - qd[:, 0])
    f3 = m.k3_n_per_m * (q[:, 1] + b * q[:, 2]) + m.c3_ns_per_m * (qd[:, 1] + b * qd[:, 2])
    q1, q2 = -f2 - f3, a * f2 - b * f3
    qdd = np.stack([(f_out - soil + f2) * (1.0 / m.m1_kg), i22 * q1 + i23 * q2,
                    i23 * q1 + i33 * q2],
                   axis=1)
    accel = qdd @ sensor_matrix(machine).T
    return SegmentResponse(q, qd, qdd, accel, w_load - soil, lifted_s, first_lift)


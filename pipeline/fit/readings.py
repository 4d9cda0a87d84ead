"""What a site engineer reads beside ``k1``: the operating point, the paper's
advice, the single-degree-of-freedom readings of common compaction meters and the
model's own lift-off prediction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.model import Machine, steady_response

from ..results.fit import FittedCurve


@dataclass(frozen=True)
class OperatingPoint:
    """Order-1 amplitudes in the steady part of a pass (medians over frames)."""

    omega_op_rad_s: float
    a1_op_m: float
    ax_op_m: float
    aphi_op_rad: float

    @property
    def isolation_pct(self) -> float:
        """``100 (1 - ax_op / a1_op)`` (%), the contract's isolation degree."""
        if not (np.isfinite(self.ax_op_m) and self.a1_op_m > 0):
            return float("nan")
        return float(100.0 * (1.0 - self.ax_op_m / self.a1_op_m))


def _in(t_s: np.ndarray, span: tuple[float, float] | None) -> np.ndarray:
    if span is None:
        return np.zeros(t_s.size, bool)
    return (t_s >= span[0]) & (t_s < span[1])


def _median_abs(values: np.ndarray | None, mask: np.ndarray) -> float:
    if values is None or not mask.any():
        return float("nan")
    v = np.abs(values[mask])
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else float("nan")


def operating_point(excitation, chassis, steady: tuple[float, float] | None) -> OperatingPoint:
    """Median excitation frequency and displacement amplitudes of the steady part.

    Parameters
    ----------
    excitation : pipeline.results.tracking.Excitation
    chassis : pipeline.results.tracking.ChassisMotion or None
    steady : (float, float) or None
        The steady sub-window (s); without one every value is NaN.
    """
    sel = _in(excitation.t_s, steady) & excitation.vibrating
    w_op = float(np.median(excitation.omega_rad_s[sel])) if sel.any() else float("nan")
    if chassis is None:
        return OperatingPoint(w_op, float("nan"), float("nan"), float("nan"))
    cs = _in(chassis.t_s, steady)
    return OperatingPoint(w_op, _median_abs(chassis.x1_m, cs), _median_abs(chassis.x_m, cs),
                          _median_abs(chassis.phi_rad, cs))


def k1_sdof_n_per_m(machine: Machine, omega_peak_rad_s: float) -> float:
    """The 1-DOF reading: drum mass alone on the soil spring, ``m1 omega_peak^2``."""
    return float(machine.m1_kg * omega_peak_rad_s**2)


def k1_kb_n_per_m(machine: Machine, omega_rad_s: float, a1_m: float,
                       k1_n_per_m: float, c1_ns_per_m: float) -> float:
    """Contact-force stiffness in the style of Anderegg and Kaufmann's ``k_B``.

    The contact force of a drum alone is the eccentric force minus the drum's
    inertia, ``Fc = m0r w^2 + m1 w^2 X1`` (phasors, ``X1`` the drum displacement);
    ``k_B = Re(Fc / X1)``. The measured amplitude ``|X1| = a1_m`` is combined with
    the phase of ``X1`` relative to the force taken from the fitted model, because
    the tracked phase has no absolute reference. It ignores the mount forces, so
    beside the 3-DOF ``k1`` it shows the multibody correction.
    """
    if not (np.isfinite(omega_rad_s) and np.isfinite(a1_m) and a1_m > 0):
        return float("nan")
    x_model = steady_response(machine, k1_n_per_m, np.array([omega_rad_s]), c1_ns_per_m).x1_m[0]
    x1 = a1_m * np.exp(1j * np.angle(x_model))
    w2 = omega_rad_s**2
    return float(np.real(machine.m0r_kgm * w2 / x1) + machine.m1_kg * w2)


def dynamic_soil_force_n(machine: Machine, k1_n_per_m: float, c1_ns_per_m: float,
                         omega_rad_s: float) -> float:
    """Amplitude of the model's dynamic soil force ``|(k1 + i w c1) X1|`` (N)."""
    x1 = steady_response(machine, k1_n_per_m, np.array([omega_rad_s]), c1_ns_per_m).x1_m[0]
    return float(abs((k1_n_per_m + 1j * omega_rad_s * c1_ns_per_m) * x1))


def contact_force_amplitude_n(machine: Machine, k1_n_per_m: float, c1_ns_per_m: float,
                              omega_rad_s: float, a1_m: float) -> float:
    """Order-1 amplitude of the dynamic soil force at the operating point (N).

    From the drum's balance, whatever the soil's law: the soil force is what
    the eccentric, the drum's inertia and the mounts leave,
    ``Fs = -(m0r w^2 + m1 (-w^2) X1 ... )``, in phasors
    ``|m0r w^2 - m1 w^2 X1 + F2|`` with ``X1`` the drum displacement and ``F2``
    the mount force. The measured amplitude ``|X1| = a1_m`` (m) carries the
    drum's motion; the phase of ``X1`` against the force and the mount force
    (scaled to ``a1_m``) come from the model at ``k1``, ``c1`` (N/m, N s/m),
    the tracked phase having no absolute reference. NaN without an amplitude.
    """
    if not (np.isfinite(omega_rad_s) and np.isfinite(a1_m) and a1_m > 0
            and np.isfinite(k1_n_per_m) and k1_n_per_m > 0):
        return float("nan")
    c1 = float(c1_ns_per_m) if np.isfinite(c1_ns_per_m) else 0.0
    w = float(omega_rad_s)
    r = steady_response(machine, k1_n_per_m, np.array([w]), c1)
    x1, x, phi = r.x1_m[0], r.x_m[0], r.phi_rad[0]
    s = a1_m / abs(x1)
    d2 = (x - machine.a_m * phi - x1) * s
    f2 = (machine.k2_n_per_m + 1j * w * machine.c2_ns_per_m) * d2
    # m1 x1'' = F + f2 + fs with x1'' = -w^2 X1 and F = m0r w^2
    fs = -machine.m1_kg * w * w * x1 * s - machine.m0r_kgm * w * w - f2
    return float(abs(fs))


def liftoff_warning(machine: Machine, k1_n_per_m: float, c1_ns_per_m: float,
                    omega_op_rad_s: float) -> str | None:
    """A warning when the fitted model predicts a negative contact force at
    ``omega_op`` (the dynamic soil force exceeds the static drum load)."""
    if not (np.isfinite(omega_op_rad_s) and omega_op_rad_s > 0):
        return None
    f_dyn = dynamic_soil_force_n(machine, k1_n_per_m, c1_ns_per_m, omega_op_rad_s)
    f_static = machine.static_drum_load_n
    if f_dyn <= f_static:
        return None
    return (f"at the fitted k1 the model's dynamic soil force at omega_op "
            f"({f_dyn / 1e3:.1f} kN) exceeds the static drum load ({f_static / 1e3:.1f} kN): "
            "the drum would lift off, and a linear fit may not apply")


def fitted_curve(machine: Machine, k1_n_per_m: float, c1_ns_per_m: float,
                 omega_max_rad_s: float, n: int = 400) -> FittedCurve:
    """The fitted model's steady displacement amplitudes up to ``omega_max``."""
    w = np.linspace(1.0, max(float(omega_max_rad_s), 50.0) * 1.1, n)
    r = steady_response(machine, k1_n_per_m, w, c1_ns_per_m)
    return FittedCurve(w, np.abs(r.x1_m), np.abs(r.x_m), np.abs(r.phi_rad))

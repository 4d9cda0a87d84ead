"""Results of the tracking stage (interfaces shared with spectral, fit, outputs)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline

#: Orders of the excitation tracked on every accelerometer.
ORDERS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)


@dataclass(frozen=True)
class Excitation:
    """The tracked excitation of one pass, on a uniform frame grid.

    Attributes
    ----------
    t_s : ndarray (n,)
        Frame times, seconds from the recording's time zero.
    omega_rad_s, omega_std_rad_s : ndarray (n,)
        Smoothed excitation frequency and its 1-sigma uncertainty (rad/s).
    domega_rad_s2 : ndarray (n,)
        Its rate of change (rad/s^2).
    theta_rad : ndarray (n,)
        Excitation phase ``integral of omega``, unwrapped; its absolute offset is
        not observable without an angle sensor, unless ``phase_absolute``.
    vibrating : ndarray (n,), bool
        Vibration on; where off, ``omega`` holds 0 and is not an estimate.
    pickup_lag_s, pickup_lag_std_s : float
        Estimated lag of the speed pickup behind the shaft, and its 1-sigma.
    drum_referenced : bool
        No pickup sample in the pass: speed and phase come from the drum alone,
        so they carry the drum's response phase (which turns by about 180
        degrees across the drum-soil resonance), not the force's.
    phase_absolute : bool
        ``theta_rad`` is the force's true angle, ``F = m0r omega^2 sin(theta)``:
        the eccentric's phase pulse fixed it (contract v2), the declared
        ``phase_pulse_delay_s`` and ``phase_ref_rad`` honoured.
    phase_std_rad : float
        1-sigma of ``theta`` from one pulse's timing at the pass's median pulse
        speed (rad): the pulses' scatter about a locally smooth phase, at least
        a CSV column's rounding to one sample (``omega / (rate sqrt 12)``).
        The tracked phase, fused over many pulses, is at least this good where
        the errors are independent. Excludes the declared tolerances of
        ``phase_pulse_delay_s`` and ``phase_ref_rad``. NaN without pulses.
    """

    t_s: np.ndarray
    omega_rad_s: np.ndarray
    omega_std_rad_s: np.ndarray
    domega_rad_s2: np.ndarray
    theta_rad: np.ndarray
    vibrating: np.ndarray
    pickup_lag_s: float
    pickup_lag_std_s: float
    drum_referenced: bool = False
    phase_absolute: bool = False
    phase_std_rad: float = float("nan")

    def phase_spline(self):
        """The phase as a callable of time: cubic Hermite interpolation with
        ``omega`` as the derivative (build it once to evaluate it often)."""
        return CubicHermiteSpline(self.t_s, self.theta_rad, self.omega_rad_s)

    def theta_at(self, t_s: np.ndarray) -> np.ndarray:
        """Phase at arbitrary times (e.g. sample times), by :meth:`phase_spline`."""
        return self.phase_spline()(t_s)

    def omega_at(self, t_s: np.ndarray) -> np.ndarray:
        return np.interp(t_s, self.t_s, self.omega_rad_s)


@dataclass(frozen=True)
class OrderAmplitudes:
    """Complex order amplitudes of the three accelerometers over a pass.

    ``drum_mps2`` etc. have shape (n_frames, len(orders)); entry ``[i, j]`` is
    the complex acceleration amplitude (m/s^2) at order ``orders[j]`` relative
    to the excitation phase ``orders[j] * theta``, with the convention
    ``a(t) = Im(A exp(i k theta))``. ``None`` for a channel that is missing.
    ``valid`` (n_frames,) is False where the input samples were invalid.
    """

    t_s: np.ndarray
    orders: tuple[float, ...]
    drum_mps2: np.ndarray
    front_mps2: np.ndarray | None
    rear_mps2: np.ndarray | None
    valid: np.ndarray
    bandwidth_hz: float
    #: Mean power of the drum's sensor noise in one order's band, ``E|A_n|^2``
    #: ((m/s^2)^2), from orders between the harmonics; NaN when unmeasured.
    drum_noise_power: float = float("nan")

    def order_index(self, order: float) -> int:
        return self.orders.index(float(order))


@dataclass(frozen=True)
class ChassisMotion:
    """Order-1 displacement amplitudes (complex) over a pass.

    ``x1_m`` drum heave, ``x_m`` chassis heave at C, ``phi_rad`` pitch, from
    acceleration divided by ``-omega^2`` per order (no double integration):
    ``x = (b u2 + a u3)/(a+b)``, ``phi = (u3 - u2)/(a+b)``.
    NaN where vibration is off or the input was invalid. ``valid`` (n,) is
    the orders' ``valid`` (drum support and vibration on); ``omega_rad_s`` the
    excitation speed at the frames.
    """

    t_s: np.ndarray
    x1_m: np.ndarray
    x_m: np.ndarray | None
    phi_rad: np.ndarray | None
    valid: np.ndarray | None = None
    omega_rad_s: np.ndarray | None = None

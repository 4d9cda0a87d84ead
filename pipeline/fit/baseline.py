"""The plain quasi-static fit, kept only as the yardstick the time-domain fit is
compared against: the steady-state ``|drum accel|(omega)`` of the model fitted to
the measured order-1 envelope against the pickup speed, run-up and run-down
together, with the naive Jacobian interval (frames taken as independent)."""

from __future__ import annotations

import numpy as np
import scipy.optimize

from pipeline.model import Machine, omega_n3, steady_response

from ..model.priors import Z95
from ..results.fit import K1Fit
from .envelope import SIGMA_S, edge_s, envelope
from .timefit import MIN_OMEGA_FRACTION, MIN_OMEGA_RAD_S


def fit_k1_quasi_static(
    machine: Machine,
    t_s: np.ndarray,
    drum_accel_mps2: np.ndarray,
    theta_rad: np.ndarray,
    pickup_omega_rad_s: np.ndarray,
    segments: list[tuple[float, float]],
    k1_init_n_per_m: float,
    frame_s: float = 0.02,
    sigma_s: float = SIGMA_S,
) -> K1Fit:
    """Quasi-static ``k1``, ``c1`` from the drum envelope against the pickup speed.

    Parameters
    ----------
    machine : Machine
    t_s, drum_accel_mps2 : ndarray (n,)
        Uniform drum samples (s, m/s^2), all valid.
    theta_rad : ndarray (n,)
        Phase used only to demodulate the envelope (its magnitude does not
        depend on the phase offset).
    pickup_omega_rad_s : ndarray (n,)
        The speed pickup at the drum's samples, as logged (rad/s).
    segments : list of (float, float)
        Run-up and run-down (s).
    k1_init_n_per_m : float
        Starting value (N/m).
    frame_s : float, optional
        Spacing of the fitted points (s).
    """
    rate = 1.0 / float(np.median(np.diff(t_s)))
    omega_min = max(MIN_OMEGA_FRACTION * omega_n3(machine, k1_init_n_per_m), MIN_OMEGA_RAD_S)
    step = max(1, int(round(frame_s * rate)))
    edge = int(np.ceil(edge_s(sigma_s) * rate))
    idx = []
    for t0, t1 in segments:
        j = np.arange(int(np.searchsorted(t_s, t0)), int(np.searchsorted(t_s, t1)), step)
        idx.append(j[(j > edge) & (j < t_s.size - edge)])
    idx = np.concatenate(idx)
    w = pickup_omega_rad_s[idx]
    keep = w >= omega_min
    idx, w = idx[keep], w[keep]
    y = np.abs(envelope(drum_accel_mps2, np.ones(t_s.size, bool), float(t_s[0]), rate,
                        theta_rad, idx, sigma_s))

    def residuals(p: np.ndarray) -> np.ndarray:
        r = steady_response(machine, float(np.exp(p[0])), w, float(np.exp(p[1])))
        return y - w**2 * np.abs(r.x1_m)

    c1_0 = 2.0 * 0.15 * np.sqrt(k1_init_n_per_m * machine.m1_kg)
    sol = scipy.optimize.least_squares(
        residuals, [np.log(k1_init_n_per_m), np.log(c1_0)], x_scale=[0.01, 0.1],
        bounds=([np.log(1e5), 0.0], [np.log(1e10), np.log(1e8)]))
    n = y.size
    s2 = float(np.sum(sol.fun**2) / max(n - 2, 1))
    cov = s2 * np.linalg.inv(sol.jac.T @ sol.jac)
    std = float(np.sqrt(cov[0, 0]))
    k1, c1 = float(np.exp(sol.x[0])), float(np.exp(sol.x[1]))
    return K1Fit(
        k1_n_per_m=k1, c1_ns_per_m=c1,
        k1_low_n_per_m=float(np.exp(sol.x[0] - Z95 * std)),
        k1_high_n_per_m=float(np.exp(sol.x[0] + Z95 * std)),
        k1_rel_std=std, lag_correction_s=0.0,
        zeta1=float(c1 / (2.0 * np.sqrt(k1 * machine.m1_kg))),
        n_frames_used=int(n), n_effective=float(n),
        residual_rms_mps2=float(np.sqrt(np.mean(sol.fun**2))),
        converged=bool(sol.success), interval_method="quasi-static, naive jacobian",
        segments=tuple((float(a), float(b)) for a, b in segments),
        omega_max_rad_s=float(np.max(w)) if w.size else float("nan"),
    )

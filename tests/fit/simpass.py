"""Simulated passes with known soil parameters, built directly on the model's
exact time response (independent of the project's simulator and tracker)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from pipeline.model import Machine, linear_response, modal_state_space, omega_n3
from pipeline.results.tracking import Excitation


def paper_damped_machine() -> Machine:
    """The paper's roller with light mount and tyre damping."""
    m = Machine.paper()
    return Machine(**{**m.__dict__, "c2_ns_per_m": 1e4, "c3_ns_per_m": 1e4})


def _ramp(t: np.ndarray, T: float, w0: float, w1: float):
    """Raised-cosine ramp from w0 to w1 over [0, T]: omega, its integral, its rate."""
    u = np.clip(t / T, 0.0, 1.0)
    w = w0 + (w1 - w0) * 0.5 * (1 - np.cos(np.pi * u))
    dw = np.where((t > 0) & (t < T), (w1 - w0) * 0.5 * np.pi / T * np.sin(np.pi * u), 0.0)
    tt = np.clip(t, 0.0, T)
    th = w0 * tt + (w1 - w0) * 0.5 * (tt - T / np.pi * np.sin(np.pi * tt / T))
    th = th + w1 * np.clip(t - T, 0.0, None)
    return w, th, dw


@dataclass
class SimPass:
    machine: Machine
    k1_n_per_m: float
    c1_ns_per_m: float
    rate_hz: float
    t_s: np.ndarray
    accel_mps2: np.ndarray  # (n, 3): drum, front, rear, noisy
    theta_rad: np.ndarray  # true
    omega_rad_s: np.ndarray
    domega_rad_s2: np.ndarray
    run_up: tuple[float, float]
    steady: tuple[float, float]
    run_down: tuple[float, float]
    omega_op_rad_s: float
    x_true: np.ndarray  # (n, 3) q

    @property
    def drum(self) -> np.ndarray:
        return self.accel_mps2[:, 0]

    @property
    def segments(self) -> list[tuple[float, float]]:
        return [self.run_up, self.run_down]

    def excitation_true(self, frame_hz: float = 100.0) -> Excitation:
        step = int(round(self.rate_hz / frame_hz))
        sl = slice(0, None, step)
        w = self.omega_rad_s[sl]
        return Excitation(self.t_s[sl], w, np.full(w.size, 1e-3), self.domega_rad_s2[sl],
                          self.theta_rad[sl], w > 1.0, 0.0, 0.0)

    def excitation_degraded(self, rng: np.random.Generator, lag_s: float = 0.04,
                            lag_std_s: float = 0.003, rpm_noise: float = 0.3,
                            pickup_hz: float = 50.0, frame_hz: float = 100.0) -> Excitation:
        """A pickup-like excitation: the true speed lagged by ``lag_s``, noisy,
        quantized to 1 rpm, sampled at ``pickup_hz``, smoothed, then shifted back
        by a lag estimate off by ``N(0, lag_std_s)``; ``theta`` integrated from it
        with an arbitrary offset."""
        tp = np.arange(self.t_s[0], self.t_s[-1], 1.0 / pickup_hz)
        w_true = np.interp(tp - lag_s, self.t_s, self.omega_rad_s)
        rpm = np.round(w_true * 60 / (2 * np.pi) + rng.normal(0, rpm_noise, tp.size))
        w_p = uniform_filter1d(rpm * 2 * np.pi / 60, size=5, mode="nearest")
        lag_est = lag_s + rng.normal(0.0, lag_std_s)
        tf = np.arange(self.t_s[0], self.t_s[-1], 1.0 / frame_hz)
        w = np.interp(tf + lag_est, tp, w_p)
        w = np.where(w < 0.5, 0.0, w)
        theta = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(tf))])
        theta = theta + rng.uniform(0, 2 * np.pi)
        dw = np.gradient(w, tf)
        wstd = np.full(w.size, 0.1)
        return Excitation(tf, w, wstd, dw, theta, w > 1.0, lag_est, lag_std_s)

    def pickup_omega(self, lag_s: float = 0.04, rpm_noise: float = 0.3,
                     rng: np.random.Generator | None = None) -> np.ndarray:
        """Raw pickup speed at the drum samples (lagged, quantized), rad/s."""
        rng = rng or np.random.default_rng(0)
        tp = np.arange(self.t_s[0], self.t_s[-1], 0.02)
        w_true = np.interp(tp - lag_s, self.t_s, self.omega_rad_s)
        rpm = np.round(w_true * 60 / (2 * np.pi) + rng.normal(0, rpm_noise, tp.size))
        return np.interp(self.t_s, tp, rpm * 2 * np.pi / 60)


def simulate_pass(
    k1_n_per_m: float = 2e7,
    zeta: float = 0.15,
    op_ratio: float = 1.8,
    t_up_s: float = 2.5,
    t_steady_s: float = 3.0,
    t_down_s: float = 2.5,
    noise_mps2: float = 0.5,
    frame_noise_mps2: float | None = None,
    rate_hz: float = 1000.0,
    idle_s: float = 0.5,
    seed: int = 0,
    machine: Machine | None = None,
) -> SimPass:
    """One pass: idle, raised-cosine run-up to ``op_ratio * omega_n3``, steady,
    run-down, idle; white noise of ``noise_mps2`` on the drum accelerometer and
    ``frame_noise_mps2`` (default a fifth of it) on the frame ones."""
    rng = np.random.default_rng(seed)
    machine = machine or paper_damped_machine()
    c1 = 2.0 * zeta * np.sqrt(k1_n_per_m * machine.m1_kg)
    w_op = op_ratio * omega_n3(machine, k1_n_per_m)
    total = 2 * idle_s + t_up_s + t_steady_s + t_down_s
    t = np.arange(int(round(total * rate_hz))) / rate_hz
    t1 = idle_s
    t2 = t1 + t_up_s
    t3 = t2 + t_steady_s
    t4 = t3 + t_down_s
    w_u, th_u, dw_u = _ramp(t - t1, t_up_s, 0.0, w_op)
    w_d, th_d, dw_d = _ramp(t - t3, t_down_s, w_op, 0.0)
    up = t < t3
    w = np.where(up, w_u, w_d)
    dw = np.where(up, dw_u, dw_d)
    th_at_t3 = w_op * (t_up_s / 2 + t_steady_s)
    th = np.where(up, th_u, th_at_t3 + th_d) + rng.uniform(0, 2 * np.pi)
    w = np.where(t >= t4, 0.0, w)
    force = machine.m0r_kgm * (w**2 * np.sin(th) - dw * np.cos(th))
    r = linear_response(modal_state_space(machine, k1_n_per_m, c1), force, 1.0 / rate_hz)
    fn = noise_mps2 / 5.0 if frame_noise_mps2 is None else frame_noise_mps2
    acc = r.point_accel_mps2 + rng.normal(0.0, 1.0, (t.size, 3)) * [noise_mps2, fn, fn]
    return SimPass(machine, k1_n_per_m, c1, rate_hz, t, acc, th, w, dw,
                   (t1, t2), (t2, t3), (t3, t4), w_op, r.q)

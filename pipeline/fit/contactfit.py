"""``k1`` through the contact loss: the unilateral-contact model fitted where
the drum left the soil.

Where the drum lifts off, the linear model's ``k1`` is biased (the soil's
force is clipped each cycle), but the physics is still known: the soil only
pushes (:mod:`pipeline.model.contact`). Over the window where contact was lost
(the resonance crossing, or the middle of steady operation), the model is
integrated for a grid of ``(k1, zeta)`` candidates at once, from the linear
steady state a second before the window, driven by the tracked excitation;
its order-1 envelope is compared with the measured one through the same
operator the linear fit uses. A second, finer grid around the best point and
a parabola through the cost along ``k1`` give the value and its curvature, so
the noise part of the interval; the machine and sensor parts are the linear
fit's (the tolerances act the same way on both models). It costs an ODE for
every candidate, so it runs only on passes that lose contact.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.stats
from scipy.interpolate import CubicHermiteSpline

from pipeline.model import Machine, modal_state_space
from pipeline.model.contact import unilateral_drum_accel

from ..model.priors import Z95
from .drum_model import drum_force_n, steady_state0
from .envelope import SIGMA_S, FrameEnvelope, edge_s, variance_inflation
from .problem import FRAME_S
from .search import parabola_vertex

#: Integration steps per sample: ``omega h <= 0.15`` at 1 kHz and 300 rad/s.
SUBSTEPS = 2
#: Linear steady state this long before the window (s): the drum is then in
#: contact, below or away from the resonance.
LEAD_S = 1.0
#: Window around the lifted frames (s): the envelope's approach and release.
PAD_S = 0.75
#: Longest window fitted (s): a steady stretch of periodic lift-off repeats
#: itself, and each second costs an integration of every candidate.
MAX_WINDOW_S = 3.0
COARSE_K1 = np.geomspace(0.6, 1.6, 13)
COARSE_ZETA = (0.5, 0.75, 1.0, 1.5, 2.0)
FINE_K1 = np.geomspace(0.94, 1.06, 9)
FINE_ZETA = (0.8, 0.9, 1.0, 1.12, 1.25)
#: 1-sigma of log k1 for what the contact fit leaves out: the machine file's
#: tolerances act on a jumping drum otherwise than on the linear model, and the
#: amplitude scale is not fitted here. Set on the robustness batch
#: (tests/physics/test_k1_honesty.py): without it, 30 of 41 contact intervals
#: covered the truth, the misses 1.1-1.8 times their half-width beyond it, two
#: 3.4 and 5.4 times; with it, 39 of 41. Checked on a batch of its own drawn
#: after (tests/physics/test_k1_contact_held_out.py): the 7 values given there
#: (partial uplift, linear and force-dependent soil, three machines) covered.
CONTACT_MODEL_STD = 0.06


@dataclass(frozen=True)
class ContactFit:
    """``k1`` of the unilateral model with its 95 % interval (N/m)."""

    k1_n_per_m: float
    k1_low_n_per_m: float
    k1_high_n_per_m: float
    zeta1: float
    window_s: tuple[float, float]
    #: 1-sigma of ``log k1`` by source: noise, machine, scale, static_load, model
    budget: dict = field(default_factory=dict)


def lifted_window(t_frames: np.ndarray, lifted: np.ndarray) -> tuple[float, float] | None:
    """The stretch around the longest run of lifted frames, padded (s)."""
    if not lifted.any():
        return None
    edges = np.flatnonzero(np.diff(np.concatenate([[0], lifted.astype(int), [0]])))
    runs = edges.reshape(-1, 2)
    i0, i1 = max(runs, key=lambda r: r[1] - r[0])
    a, b = float(t_frames[i0]) - PAD_S, float(t_frames[i1 - 1]) + PAD_S
    if b - a > MAX_WINDOW_S:
        mid = 0.5 * (a + b)
        a, b = mid - 0.5 * MAX_WINDOW_S, mid + 0.5 * MAX_WINDOW_S
    return a, b


class _Window:
    """The measured envelope over one window and the drive to simulate it."""

    def __init__(self, machine, t, meas, valid, theta, omega, domega, window):
        rate = 1.0 / float(np.median(np.diff(t)))
        edge = int(np.ceil(edge_s(SIGMA_S) * rate))
        i0 = max(0, int(np.searchsorted(t, window[0] - LEAD_S)))
        j0, j1 = (int(np.searchsorted(t, w)) for w in window)
        i1 = min(t.size, j1 + edge)
        step = max(1, int(round(FRAME_S * rate)))
        idx = np.arange(max(j0, i0 + edge), min(j1, i1 - edge), step)
        self.idx = idx[valid[idx]] - i0
        self.ok = self.idx.size >= 8
        sl = slice(i0, i1)
        self.env = FrameEnvelope(valid[sl], rate, theta[sl], self.idx, SIGMA_S)
        self.z_meas = self.env.magnitude(np.where(valid[sl], meas[sl], 0.0))
        self.theta, self.omega = theta[sl], omega[sl]
        self.dt = 1.0 / rate
        tt = np.arange(self.theta.size) * self.dt
        th_s = CubicHermiteSpline(tt, self.theta, self.omega)
        w_s = CubicHermiteSpline(tt, self.omega, domega[sl])
        th_h = np.arange(2 * SUBSTEPS * (tt.size - 1) + 1) * (self.dt / (2 * SUBSTEPS))
        self.force_half = drum_force_n(machine, th_s(th_h), w_s(th_h), np.interp(th_h, tt,
                                                                                 domega[sl]))

    def costs(self, machine, k1, c1, scale, load=None) -> np.ndarray:
        z0 = np.stack([steady_state0(machine, float(a), float(b), float(self.theta[0]),
                                     float(self.omega[0]), modal_state_space(machine, a, b))
                       if self.omega[0] > 1.0 else np.zeros(6) for a, b in zip(k1, c1,
                                                                               strict=True)])
        acc, _ = unilateral_drum_accel(machine, k1, c1, self.force_half,
                                       self.dt / SUBSTEPS, SUBSTEPS, z0, load)
        z = np.stack([self.env.magnitude(a) for a in acc])
        return np.sum((self.z_meas[None, :] - np.asarray(scale)[:, None] * z) ** 2, axis=1)


def fit_k1_contact(machine: Machine, t, meas, valid, theta, omega, domega,
                   window: tuple[float, float], k1_linear: float, zeta_linear: float,
                   scale: float, scale_std: float, machine_log_std: float,
                   load_std: float = 0.0) -> ContactFit | None:
    """Fit the unilateral model over ``window`` (s); None where the cost has no
    interior minimum (the data do not determine ``k1`` through the contact loss).

    Parameters
    ----------
    machine : Machine
    t, meas, valid, theta, omega, domega : ndarray (n,)
        Drum samples of the pass (s, m/s^2) and the tracked excitation at them.
    window : (float, float)
        Where contact was lost, padded (s).
    k1_linear, zeta_linear : float
        The linear fit's values: the grid's centre.
    scale, scale_std : float
        The drum amplitude scale taken (the machine file's: 1) and its prior
        1-sigma (log); its effect on ``k1`` joins the interval.
    machine_log_std : float
        1-sigma of ``log k1`` from the machine file's tolerances (the linear
        fit's; they act on both models alike).
    load_std : float
        1-sigma of ``log W``, the static drum load at which the soil lets go
        (:func:`pipeline.model.tolerances.static_load_tolerance`); its effect
        on ``k1`` joins the interval (the linear model has no such term).
    """
    w = _Window(machine, t, meas, valid, theta, omega, domega, window)
    if not w.ok:
        return None
    m1 = machine.m1_kg
    kk, zz = np.meshgrid(k1_linear * COARSE_K1, zeta_linear * np.asarray(COARSE_ZETA),
                         indexing="ij")
    cost = w.costs(machine, kk.ravel(), _c1(kk.ravel(), zz.ravel(), m1),
                   np.full(kk.size, scale)).reshape(kk.shape)
    i, j = np.unravel_index(int(np.argmin(cost)), kk.shape)
    if i in (0, kk.shape[0] - 1):
        return None
    return _fine(w, machine, float(kk[i, j]), float(zz[i, j]), scale, scale_std,
                 machine_log_std, load_std, window)


def _c1(k1, zeta, m1):
    return 2 * zeta * np.sqrt(k1 * m1)


def _fine(w: _Window, machine, k_c, z_c, scale, scale_std, machine_log_std, load_std,
          window) -> ContactFit | None:
    """The fine grid around the coarse minimum and, along ``k1``, the scale and
    the static load one standard deviation either way: their shares of the
    interval (the linear fit's scale is itself biased by the lift-off, so the
    contact model takes the machine file's, under its prior)."""
    nk, w0 = FINE_K1.size, machine.static_drum_load_n
    n_lines = 4 if load_std else 2  # without a load tolerance, no load lines
    kf, zf = np.meshgrid(k_c * FINE_K1, z_c * np.asarray(FINE_ZETA), indexing="ij")
    line = np.tile(k_c * FINE_K1, n_lines)
    ks = np.concatenate([kf.ravel(), line])
    zs = np.concatenate([zf.ravel(), np.full(line.size, z_c)])
    ones = np.ones(nk)
    ss = scale * np.concatenate([np.ones(kf.size), np.exp(scale_std) * ones,
                                 np.exp(-scale_std) * ones, *([ones] * (n_lines - 2))])
    loads = w0 * np.concatenate([np.ones(kf.size + 2 * nk), *[np.exp(sg * load_std) * ones
                                                              for sg in (1, -1)][:n_lines - 2]])
    all_costs = w.costs(machine, ks, _c1(ks, zs, machine.m1_kg), ss, loads)
    fine = all_costs[:kf.size].reshape(kf.shape)
    i, j = np.unravel_index(int(np.argmin(fine)), kf.shape)
    if i in (0, kf.shape[0] - 1):
        return None
    x = np.log(kf[:, j])
    x0 = parabola_vertex(x, fine[:, j], i)
    c0, c1, c2 = fine[i - 1:i + 2, j]
    curv = (c0 - 2 * c1 + c2) / (x[i] - x[i - 1]) ** 2  # d2 cost / d(log k1)^2
    if not curv > 0:
        return None
    xl = np.log(k_c * FINE_K1)
    v = [_vertex(xl, all_costs[kf.size + o * nk:kf.size + (o + 1) * nk])
         for o in range(n_lines)] + [0.0] * (4 - n_lines)
    scale_part = 0.5 * abs(v[0] - v[1]) if np.isfinite(v[0] - v[1]) else scale_std
    # a vertex off the line: the load moves k1 by more than the fine grid spans
    load_part = 0.5 * abs(v[2] - v[3]) if np.isfinite(v[2] - v[3]) else float(
        np.log(FINE_K1[-1]))
    n = w.idx.size
    infl = variance_inflation(FRAME_S, SIGMA_S)
    s2 = float(fine[i, j]) / max(n - 2, 1) * infl
    noise_std = float(np.sqrt(2.0 * s2 / curv))
    tq = float(scipy.stats.t.ppf(0.975, max(n / infl - 2, 1.0)))
    budget = {"noise": noise_std, "machine": machine_log_std, "scale": scale_part,
              "static_load": load_part, "model": CONTACT_MODEL_STD}
    half = float(np.sqrt((tq * noise_std) ** 2 + Z95**2 * sum(
        b**2 for key, b in budget.items() if key != "noise")))
    k1 = float(np.exp(x0))
    return ContactFit(k1, k1 * np.exp(-half), k1 * np.exp(half), float(zf[i, j]), window,
                      budget)


def _vertex(x: np.ndarray, cost: np.ndarray) -> float:
    i = int(np.argmin(cost))
    return parabola_vertex(x, cost, i) if 0 < i < x.size - 1 else float("nan")

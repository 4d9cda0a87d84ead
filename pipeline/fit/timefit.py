"""The core ``k1`` fit: the model's time-domain drum response to the tracked
excitation, compared with the measured one through the order-1 envelope.

Why the time domain: the sweep through ``omega_n3`` takes about a second, not
slow against the resonance's time constant, so the drum envelope lags the
steady-state curve (the peak moves up on run-up, down on run-down). Simulating
the model with the tracked ``theta(t)``, ``omega(t)`` and demodulating model and
measurement the same way carries that lag, and the filter's, on both sides.
Envelope magnitudes are fitted, which a constant or slowly drifting error of the
tracked phase does not touch. A pickup-lag error shifts run-up and run-down
the opposite way, so the fit carries a small time-base correction with the
tracker's lag uncertainty as its prior.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.stats
from scipy.ndimage import gaussian_filter1d

from pipeline.model import Machine, modal_state_space, omega_n3

from .drum_model import drive_force, simulate_drum_accel
from .envelope import SIGMA_S, FrameEnvelope, edge_s, variance_inflation
from .phase import corrected_drive, phase_correction
from .search import grid_argmin, parabola_vertex, reweighted_start
from .types import K1Fit

#: Simulation lead before each segment (s), started from the steady state:
#: several time constants of the drum-soil mode even at 5 % damping.
LEAD_S = 1.5
#: Lowest frequency fitted, as a fraction of the initial ``omega_n3``: below it
#: the drum barely responds and the image at ``2 theta`` nears the baseband.
MIN_OMEGA_FRACTION = 0.5
MIN_OMEGA_RAD_S = 40.0
#: Spacing of the fitted envelope samples (s); the interval accounts for their
#: correlation.
FRAME_S = 0.02
K1_BOUNDS_N_PER_M = (1e5, 1e10)
#: Span of the coarse starting grid (N/m): soils from loose fill to rock.
BROAD_GRID_N_PER_M = (3e6, 3e8)
#: Starting damping ratios of the coarse grid.
ZETA_GRID = (0.06, 0.15, 0.3)
#: Correlation time assumed for the tracker's frequency error (s): a crossing
#: of the resonance band longer than this averages part of it out. Set against
#: the end-to-end calibration batch (errors over stated sigma: rms 0.85 at
#: 0.05 s, 0.70 at 0.15 s, with 95 % coverage either way).
TRACK_CORRELATION_S = 0.05
#: Band around ``omega_n3`` whose frequency error moves ``k1`` (fraction).
NEAR_BAND = 0.2
#: Refits with the drive's phase rebuilt from the drum (excitation from the
#: drum alone); each round moves ``k1`` by a fraction of the previous one.
PHASE_ROUNDS = 4

#: Solver tolerances on the step (relative to ``|log p|``) and the cost: a few
#: 1e-6 in ``log k1``, some hundred times inside the narrowest stated interval
#: (about 0.1 %), so tighter ones buy model evaluations and no accuracy.
XTOL = 1e-7
FTOL = 1e-10
#: Step tolerance of the first solve when a second, reweighted one follows
#: (with a lag prior): that solve only gives the noise level and the start of
#: the second, which ends at ``XTOL``.
XTOL_FIRST = 1e-5


@dataclass(frozen=True)
class _Segment:
    i0: int  # simulation span [i0, i1) in samples
    i1: int
    idx: np.ndarray  # fitted samples, indices into the span


def _segments(t_s, valid, omega, segments, omega_min, rate_hz, sigma_s) -> list[_Segment]:
    n = t_s.size
    edge = int(np.ceil(edge_s(sigma_s) * rate_hz))
    step = max(1, int(round(FRAME_S * rate_hz)))
    lead = int(round(LEAD_S * rate_hz))
    out = []
    for t0, t1 in segments:
        j0, j1 = int(np.searchsorted(t_s, t0)), int(np.searchsorted(t_s, t1))
        i0, i1 = max(0, j0 - lead), min(n, j1 + edge)
        cand = np.arange(j0, j1, step)
        # clear of the span's edges, where the kernel is cut
        cand = cand[(cand >= i0 + edge) & (cand < i1 - edge)]
        cand = cand[(omega[cand] >= omega_min) & valid[cand]]
        if cand.size >= 8:
            out.append(_Segment(i0, i1, cand - i0))
    return out


def fit_k1(
    machine: Machine,
    t_s: np.ndarray,
    drum_accel_mps2: np.ndarray,
    valid: np.ndarray,
    theta_rad: np.ndarray,
    omega_rad_s: np.ndarray,
    domega_rad_s2: np.ndarray,
    segments: list[tuple[float, float]],
    k1_init_n_per_m: float | None,
    lag_std_s: float = 0.0,
    omega_std_rad_s: np.ndarray | None = None,
    sigma_s: float = SIGMA_S,
    phase_from_drum: bool = False,
) -> K1Fit | None:
    """Fit ``k1``, ``c1`` (and a time-base correction) to the drum envelope.

    Parameters
    ----------
    machine : Machine
        Roller parameters; ``c2``, ``c3`` from it.
    t_s : ndarray (n,)
        Uniform sample times of the drum accelerometer (s).
    drum_accel_mps2 : ndarray (n,)
        Measured drum acceleration (m/s^2); NaN allowed where ``valid`` is False.
    valid : ndarray (n,), bool
        Usable samples.
    theta_rad, omega_rad_s, domega_rad_s2 : ndarray (n,)
        Tracked excitation phase (rad), frequency (rad/s) and its rate (rad/s^2)
        at the drum's sample times.
    segments : list of (float, float)
        Sweep segments to fit (run-up, run-down), seconds.
    k1_init_n_per_m : float or None
        Starting value (e.g. from the resonance peak); None searches a broad grid.
    lag_std_s : float, optional
        1-sigma uncertainty of the tracker's pickup lag (s); 0 fixes the time base.
    omega_std_rad_s : ndarray (n,), optional
        1-sigma of the tracked frequency (rad/s); propagated into the interval as
        a frequency-scale error of each segment.
    sigma_s : float, optional
        Width of the envelope's Gaussian low-pass (s).
    phase_from_drum : bool, optional
        The excitation was tracked from the drum alone (no pickup): its phase
        carries the drum's response phase, which is taken out of the drive by
        :mod:`.phase` in ``PHASE_ROUNDS`` refits.

    Returns
    -------
    K1Fit or None
        None when no segment holds enough usable samples.
    """
    t_s = np.asarray(t_s, float)
    rate = 1.0 / float(np.median(np.diff(t_s)))
    dt = 1.0 / rate
    valid = np.asarray(valid, bool) & np.isfinite(drum_accel_mps2)
    meas = np.where(valid, drum_accel_mps2, 0.0)
    theta = np.asarray(theta_rad, float)
    omega = np.asarray(omega_rad_s, float)
    domega = np.asarray(domega_rad_s2, float)
    broad = np.geomspace(*BROAD_GRID_N_PER_M, 13)
    local = None if k1_init_n_per_m is None else k1_init_n_per_m * np.geomspace(0.7, 1.4, 7)
    k1_low = broad[0] if local is None else local[0]
    omega_min = max(MIN_OMEGA_FRACTION * omega_n3(machine, float(k1_low)), MIN_OMEGA_RAD_S)
    segs = _segments(t_s, valid, omega, segments, omega_min, rate, sigma_s)
    if not segs:
        return None

    # one envelope operator per span, for the measured drum and every simulated
    # one alike; it removes the span's mean first: a sensor bias would leak into
    # the lowest fitted frequencies, which lie close to the low-pass corner
    sim_envelope = {id(s): FrameEnvelope(valid[s.i0:s.i1], rate, theta[s.i0:s.i1], s.idx,
                                         sigma_s) for s in segs}
    z_meas = [sim_envelope[id(s)].magnitude(meas[s.i0:s.i1]) for s in segs]
    fit_lag = lag_std_s > 0
    # the drive of each segment's span: the tracked excitation, or, with the
    # phase rebuilt from the drum, the corrected one
    drive = {id(s): (theta[s.i0:s.i1], omega[s.i0:s.i1], domega[s.i0:s.i1]) for s in segs}

    modal_cache: dict[tuple[float, float], object] = {}

    def modal(k1: float, c1: float):
        # the segments (and the time-base step of the Jacobian) share k1, c1
        key = (k1, c1)
        if key not in modal_cache:
            if len(modal_cache) > 64:
                modal_cache.clear()
            modal_cache[key] = modal_state_space(machine, k1, c1)
        return modal_cache[key]

    force_cache: dict[tuple[int, float], tuple[np.ndarray, int]] = {}

    def sim_env(p: np.ndarray, s: _Segment, bump: np.ndarray | None = None) -> np.ndarray:
        k1, c1 = np.exp(p[0]), np.exp(p[1])
        tau = float(p[2]) if fit_lag else 0.0
        th, w, dw = drive[id(s)]
        if tau:
            th, w = th + w * tau + 0.5 * dw * tau**2, w + dw * tau
        force = None
        if bump is not None:
            # a relative frequency error eps*bump(t), the phase its integral
            dw = dw * (1.0 + bump) + w * np.gradient(bump, dt)
            th = th + np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] * bump[1:]
                                                              + w[:-1] * bump[:-1]) * dt)])
            w = w * (1.0 + bump)
        else:
            # the grid and the k1, c1 columns of the Jacobian share the drive
            key = (id(s), tau)
            if key not in force_cache:
                if len(force_cache) > 16:
                    force_cache.clear()
                force_cache[key] = drive_force(machine, th, w, dw, dt)
            force = force_cache[key]
        return sim_envelope[id(s)].magnitude(simulate_drum_accel(
            machine, k1, c1, th, w, dw, dt, modal(k1, c1), force))

    def envelopes(p: np.ndarray) -> list[np.ndarray]:
        return [sim_env(p, s) for s in segs]

    weight = [1.0]

    def residuals(p: np.ndarray) -> np.ndarray:
        r = np.concatenate([zm - zs for zm, zs in zip(z_meas, envelopes(p), strict=True)])
        r = r / weight[0]
        return np.append(r, p[2] / lag_std_s) if fit_lag else r

    def grid_best(k1_values: np.ndarray) -> tuple[float, np.ndarray | None, int]:
        """Best point of the (k1, zeta) grid, searched along k1 at the middle
        zeta and then along zeta and k1 around that, each line until its best
        lies between evaluated neighbours (or on the grid's edge); the start
        refined between the grid points."""
        costs = np.full((k1_values.size, len(ZETA_GRID)), np.nan)

        def cost(i: int, j: int) -> float:
            if np.isnan(costs[i, j]):
                c = float(np.sum(residuals(start_point(k1_values[i], ZETA_GRID[j])) ** 2))
                costs[i, j] = c if np.isfinite(c) else np.inf
            return float(costs[i, j])

        j = len(ZETA_GRID) // 2
        for i in range(k1_values.size):
            cost(i, j)
        best = None
        while best != grid_argmin(costs):
            best = grid_argmin(costs)
            i, j = best
            # both neighbours of the best along each line, so it is a minimum of
            # the lines through it, and the vertices below have their points
            for di in (-1, 1):
                if 0 <= i + di < k1_values.size:
                    cost(i + di, j)
            for jj in range(len(ZETA_GRID)):
                cost(i, jj)
        i, j = best
        if not np.isfinite(costs[i, j]):
            return (np.inf, None, -1)
        # the start between the grid points: the vertex of the parabola through
        # the best point and its neighbours, along k1 and along zeta
        log_k1 = parabola_vertex(np.log(k1_values), costs[:, j], i)
        log_zeta = parabola_vertex(np.log(ZETA_GRID), costs[i, :], j)
        return (float(costs[i, j]), start_point(np.exp(log_k1), np.exp(log_zeta)), int(i))

    def start_point(k1: float, zeta: float) -> np.ndarray:
        c1 = 2.0 * zeta * np.sqrt(k1 * machine.m1_kg)
        return np.array([np.log(k1), np.log(c1)] + ([0.0] if fit_lag else []))

    # coarse grid: the envelope misfit has side minima when a guess is far off;
    # around a first guess first, the broad grid when the best lies on its edge
    best = None
    if local is not None:
        best = grid_best(local)
    if best is None or best[2] in (0, local.size - 1):
        b2 = grid_best(broad)
        best = b2 if best is None or b2[0] < best[0] else best
    if best[1] is None:
        return None
    lo = [np.log(K1_BOUNDS_N_PER_M[0]), 0.0] + ([-0.2] if fit_lag else [])
    hi = [np.log(K1_BOUNDS_N_PER_M[1]), np.log(1e8)] + ([0.2] if fit_lag else [])
    scale = [0.01, 0.1] + ([1e-3] if fit_lag else [])

    def solve(p_start, xtol=XTOL):
        return scipy.optimize.least_squares(
            residuals, p_start, bounds=(lo, hi), x_scale=scale, diff_step=1e-6,
            method="trf", xtol=xtol, ftol=FTOL, max_nfev=200)

    n = sum(s.idx.size for s in segs)
    npar = best[1].size
    sol = solve(best[1], XTOL_FIRST if fit_lag and not phase_from_drum else XTOL)
    if phase_from_drum:
        for _ in range(PHASE_ROUNDS):
            k1_before = sol.x[0]
            _rebuild_drive(drive, segs, sol.x, machine, meas, valid, dt, sigma_s)
            force_cache.clear()
            sol = solve(sol.x)
            if abs(sol.x[0] - k1_before) < 1e-4:
                break
    e = sol.fun[:n] * weight[0]
    s2 = float(np.sum(e**2) / max(n - npar, 1))
    inflation = max(variance_inflation(FRAME_S, sigma_s), _empirical_inflation(e, segs))
    if fit_lag:
        # the data's weight against the lag prior: noise level and correlation;
        # the reweighted solve starts from the Gauss-Newton step that the new
        # weight asks of the first solve's Jacobian
        weight[0] = np.sqrt(s2 * inflation)
        sol = solve(reweighted_start(sol, n, weight[0], lo, hi))
        e = sol.fun[:n] * weight[0]
        J = sol.jac
    else:
        # a common weight does not move the optimum: rescale the Jacobian
        J = sol.jac / np.sqrt(s2 * inflation)
    try:
        cov = np.linalg.inv(J.T @ J)
        full_rank = bool(np.linalg.matrix_rank(J) == npar)
    except np.linalg.LinAlgError:
        cov, full_rank = np.full((npar, npar), np.inf), False
    track_var = 0.0
    if omega_std_rad_s is not None and full_rank:
        track_var = _tracking_variance(sol.x, segs, J, cov, sim_env, weight[0] if fit_lag else
                                       np.sqrt(s2 * inflation), omega, omega_std_rad_s,
                                       omega_n3(machine, float(np.exp(sol.x[0]))), dt)
        cov = cov.copy()
        cov[0, 0] += track_var
    n_eff = n / inflation
    std = float(np.sqrt(max(cov[0, 0], 0.0)))
    tq = float(scipy.stats.t.ppf(0.975, max(n_eff - npar, 1.0)))
    k1, c1 = float(np.exp(sol.x[0])), float(np.exp(sol.x[1]))
    return K1Fit(
        k1_n_per_m=k1, c1_ns_per_m=c1,
        k1_low_n_per_m=float(np.exp(sol.x[0] - tq * std)),
        k1_high_n_per_m=float(np.exp(sol.x[0] + tq * std)),
        k1_rel_std=std,
        lag_correction_s=float(sol.x[2]) if fit_lag else 0.0,
        zeta1=float(c1 / (2.0 * np.sqrt(k1 * machine.m1_kg))),
        n_frames_used=int(n), n_effective=float(n_eff),
        residual_rms_mps2=float(np.sqrt(np.mean(e**2))),
        # an optimum on a bound is no minimum of the data's misfit
        converged=bool(sol.success and full_rank and np.isfinite(std)
                       and not np.any(sol.active_mask[:2])),
        interval_method="jacobian, autocorrelation-corrected, t" + (", lag prior" if fit_lag
                                                                    else "")
        + (", tracking error" if track_var > 0 else ""),
        segments=tuple((float(t_s[s.i0 + s.idx[0]]), float(t_s[s.i0 + s.idx[-1]]))
                       for s in segs),
        omega_max_rad_s=float(max(np.max(omega[s.i0 + s.idx]) for s in segs)),
    )


def _rebuild_drive(drive: dict, segs, p, machine, meas, valid, dt, sigma_s) -> None:
    """Replace each span's drive by the tracked one plus the phase correction
    that makes the model's response phase match the measured drum's (:mod:`.phase`)."""
    k1, c1 = float(np.exp(p[0])), float(np.exp(p[1]))
    for s in segs:
        sl = slice(s.i0, s.i1)
        th, w, dw = drive[id(s)]
        sim = simulate_drum_accel(machine, k1, c1, th, w, dw, dt)
        c = phase_correction(meas[sl], sim, valid[sl], th, 1.0 / dt, sigma_s)
        drive[id(s)] = corrected_drive(th, w, dw, c, dt)


def _tracking_variance(p, segs, J, cov, sim_env, weight, omega, omega_std, wn3, dt) -> float:
    """Variance of ``log k1`` from the tracker's frequency error, to first order.

    In each segment the frequency within the band around ``omega_n3`` is taken
    as off by a common relative ``eps`` (a smooth bump over the band): its
    1-sigma is the tracker's relative ``omega_std`` there, reduced by
    ``sqrt(T_corr / T_near)`` for a crossing longer than the error's
    correlation time. ``dp/deps = -(J^T J)^-1 J^T J_eps`` is the optimum's shift.
    """
    h = 1e-4
    var = 0.0
    start = 0
    for s in segs:
        w = omega[s.i0:s.i1]
        band = (np.abs(w / wn3 - 1.0) <= NEAR_BAND).astype(float)
        m = s.idx.size
        if band.any():
            bump = gaussian_filter1d(band, 0.05 / dt, mode="nearest")
            rel = np.asarray(omega_std)[s.i0:s.i1][band > 0] / w[band > 0]
            eps = float(np.median(rel)) * min(1.0, np.sqrt(TRACK_CORRELATION_S
                                                            / (band.sum() * dt)))
            j_eps = np.zeros(J.shape[0])
            j_eps[start:start + m] = -(sim_env(p, s, h * bump) - sim_env(p, s)) / h / weight
            dp = -cov @ (J.T @ j_eps)
            var += float(dp[0] ** 2) * eps**2
        start += m
    return var


def _empirical_inflation(e: np.ndarray, segs: list[_Segment]) -> float:
    """``1 + 2 sum w_l rho_l`` from the residuals themselves (Bartlett taper over
    a few kernel widths): catches correlated misfit beyond the low-passed noise."""
    max_lag = int(np.ceil(6.0 * SIGMA_S / FRAME_S))
    num = np.zeros(max_lag + 1)
    den = 0.0
    start = 0
    for s in segs:
        x = e[start:start + s.idx.size]
        start += s.idx.size
        x = x - x.mean()
        for lag in range(min(max_lag, x.size - 1) + 1):
            num[lag] += float(np.dot(x[:x.size - lag], x[lag:]))
        den += float(np.dot(x, x))
    if den <= 0:
        return 1.0
    w = 1.0 - np.arange(max_lag + 1) / (max_lag + 1)
    return float(max(1.0, 1.0 + 2.0 * np.sum(w[1:] * num[1:] / den)))

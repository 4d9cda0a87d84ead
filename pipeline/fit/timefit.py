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
tracker's lag uncertainty as its prior; a sensor-gain or ``m0r`` error scales
the whole envelope, so the fit carries an amplitude scale under the prior
their tolerances give (:mod:`.problem`). The interval then adds the machine
file's tolerances (:mod:`.budget`), and the pass is tested for whether the
model reproduces it at all (:mod:`.adequacy`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.optimize

from pipeline.model import Machine, omega_n3
from pipeline.model.tolerances import scale_tolerance

from ..model.priors import Z95
from ..results.fit import K1Fit
from .adequacy import ends_agreement, envelope_noise_var, segment_fit
from .drum_model import simulate_drum_accel
from .envelope import SIGMA_S, variance_inflation
from .phase import corrected_drive, phase_correction
from .problem import FRAME_S, EnvelopeProblem, sweep_segments
from .search import grid_argmin, parabola_vertex, reweighted_start
from .summary import NEAR_BAND, TRACK_CORRELATION_S, summarize_fit  # noqa: F401 (re-export)
from .verdict import UNIT_FACTOR

#: Lowest frequency fitted, as a fraction of the initial ``omega_n3``: below it
#: the drum barely responds and the image at ``2 theta`` nears the baseband.
MIN_OMEGA_FRACTION = 0.5
MIN_OMEGA_RAD_S = 40.0
K1_BOUNDS_N_PER_M = (1e5, 1e10)
#: Span of the coarse starting grid (N/m): soils from loose fill to rock.
BROAD_GRID_N_PER_M = (3e6, 3e8)
#: Starting damping ratios of the coarse grid.
ZETA_GRID = (0.06, 0.15, 0.3)
#: Refits with the drive's phase rebuilt from the drum (excitation from the
#: drum alone); each round moves ``k1`` by a fraction of the previous one.
PHASE_ROUNDS = 4
#: Solver tolerances on the step (relative to ``|log p|``) and the cost: a few
#: 1e-6 in ``log k1``, some hundred times inside the narrowest stated interval
#: (about 0.1 %), so tighter ones buy model evaluations and no accuracy.
XTOL = 1e-7
FTOL = 1e-10
#: Step tolerance of the first solve, which only gives the noise level and the
#: start of the reweighted one.
XTOL_FIRST = 1e-5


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
    scale_std: float | None = None,
    segment_names: tuple[str, ...] | None = None,
    force_factors: dict[str, float] | None = None,
) -> K1Fit | None:
    """Fit ``k1``, ``c1``, the amplitude scale (and a time-base correction) to
    the drum envelope, with the interval and the model-adequacy figures.

    Parameters
    ----------
    machine : Machine
        Roller parameters and their tolerances (declared or default).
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
        1-sigma of the tracked frequency (rad/s); propagated into the interval.
    sigma_s : float, optional
        Width of the envelope's Gaussian low-pass (s).
    phase_from_drum : bool, optional
        The excitation was tracked from the drum alone (no pickup): its phase
        is rebuilt by :mod:`.phase` in ``PHASE_ROUNDS`` refits.
    scale_std : float, optional
        Prior 1-sigma of the log amplitude scale; default from the machine's
        ``drum_gain`` and ``m0r_kgm`` tolerances; 0 fixes the scale at 1.
    segment_names : tuple of str, optional
        Names of ``segments`` (``up``, ``down``) for the per-end fits.
    force_factors : dict, optional
        Per segment name, the eccentric moment in force over ``machine.m0r_kgm``
        (an amplitude setting changed inside the pass).

    Returns
    -------
    K1Fit or None
        None when no segment holds enough usable samples.

    Examples
    --------
    >>> import numpy as np
    >>> from pipeline.model import Machine
    >>> fit_k1(Machine.paper(), np.arange(100) / 1e3, np.zeros(100), np.ones(100, bool),
    ...        np.zeros(100), np.zeros(100), np.zeros(100), [(0.0, 0.1)], None) is None
    True
    """
    t_s = np.asarray(t_s, float)
    rate = 1.0 / float(np.median(np.diff(t_s)))
    valid = np.asarray(valid, bool) & np.isfinite(drum_accel_mps2)
    meas = np.where(valid, drum_accel_mps2, 0.0)
    theta = np.asarray(theta_rad, float)
    omega = np.asarray(omega_rad_s, float)
    if scale_std is None:
        scale_std = scale_tolerance(machine)
    broad = np.geomspace(*BROAD_GRID_N_PER_M, 13)
    local = None if k1_init_n_per_m is None else k1_init_n_per_m * np.geomspace(0.7, 1.4, 7)
    k1_low = broad[0] if local is None else local[0]
    omega_min = max(MIN_OMEGA_FRACTION * omega_n3(machine, float(k1_low)), MIN_OMEGA_RAD_S)
    names = segment_names or ("up", "down")[:len(segments)]
    segs = sweep_segments(t_s, valid, omega, segments, omega_min, rate, sigma_s, names)
    if not segs:
        return None
    prob = EnvelopeProblem(machine, meas, valid, theta, omega,
                           np.asarray(domega_rad_s2, float), segs, rate, sigma_s,
                           scale_std, lag_std_s, force_factors)
    best = _grid_start(prob, local, broad)
    if best is None:
        return None
    s_grid = prob.scale(best[1])
    if not (1.0 / UNIT_FACTOR <= s_grid <= UNIT_FACTOR):
        # the data's own amplitude scale, before any prior pulls it: samples in
        # another unit, or another machine's file; the pass says so, no solve
        return _scale_only(prob, s_grid, omega)
    bounds = prob.bounds(K1_BOUNDS_N_PER_M)
    n = prob.n_data()
    inflation0 = variance_inflation(FRAME_S, sigma_s)
    # the grid's misfit gives a first noise level, so the priors weigh right
    prob.weight = float(np.sqrt(max(best[0], 1e-30) / max(n - prob.npar, 1) * inflation0))
    sol = _solve(prob, best[1], bounds, XTOL_FIRST)
    if phase_from_drum:
        for _ in range(PHASE_ROUNDS):
            k1_before = sol.x[0]
            _rebuild_drive(prob, sol.x)
            sol = _solve(prob, sol.x, bounds, XTOL_FIRST)
            if abs(sol.x[0] - k1_before) < 1e-4:
                break
    e = sol.fun[:n] * prob.weight
    s2 = float(np.sum(e**2) / max(n - prob.npar, 1))
    inflation = max(inflation0, _empirical_inflation(e, prob))
    w_new = float(np.sqrt(s2 * inflation))
    start = reweighted_start(sol, n, w_new / prob.weight, bounds[0], bounds[1])
    prob.weight = w_new
    sol = _solve(prob, start, bounds, XTOL)
    noise_var = envelope_noise_var(t_s, meas, valid, theta, omega, sigma_s)
    omega_std = None if omega_std_rad_s is None else np.asarray(omega_std_rad_s, float)
    fit = summarize_fit(prob, sol, inflation, omega_std, noise_var, phase_from_drum, t_s)
    if fit is not None and len(segs) == 2 and not phase_from_drum:
        fit = _with_ends(prob, sol, bounds, fit)
    if fit is not None and fit.converged:
        fit = replace(fit, law_alt=_law_alternative(prob, sol, bounds))
    return fit


def _law_alternative(prob: EnvelopeProblem, sol, bounds) -> dict:
    """The same data under a frequency-independent loss factor
    (:mod:`.damping_law`): ``k1``, ``c1`` at ``omega_n3``, the scale and the
    misfit, refitted from the viscous optimum; {} where it does not converge."""
    prob.law_n = 1.0
    try:
        alt = _solve(prob, sol.x, bounds, XTOL)
    finally:
        prob.law_n = 0.0
    if not alt.success:
        return {}
    k1 = float(np.exp(alt.x[0]))
    return {"k1": k1, "c1": float(np.exp(alt.x[1])), "scale": prob.scale(alt.x),
            "omega_ref": omega_n3(prob.machine, k1), "cost": float(alt.cost),
            "cost_viscous": float(sol.cost), "n": prob.n_data()}


def _scale_only(prob: EnvelopeProblem, scale: float, omega) -> K1Fit:
    """A fit that stopped at its grid: only the amplitude scale is reported."""
    nan = float("nan")
    return K1Fit(nan, nan, nan, nan, nan, 0.0, nan, prob.n_data(), nan, nan, False,
                 "stopped at the grid: amplitude scale far from the machine file's",
                 (), float(max(np.max(omega[s.i0 + s.idx]) for s in prob.segs)), scale=scale)


def _grid_start(prob: EnvelopeProblem, local, broad):
    """Coarse grid around the first guess (the broad one when the best lies on
    its edge): the envelope misfit has side minima when a guess is far off."""
    best = None
    if local is not None:
        best = _grid_best(prob, local)
    if best is None or best[2] in (0, local.size - 1):
        b2 = _grid_best(prob, broad)
        best = b2 if best is None or b2[0] < best[0] else best
    return None if best[1] is None else best


def _grid_best(prob: EnvelopeProblem, k1_values: np.ndarray):
    """Best point of the (k1, zeta) grid, searched along k1 at the middle zeta
    and then along zeta and k1 around that, each line until its best lies
    between evaluated neighbours; the start refined between the grid points."""
    costs = np.full((k1_values.size, len(ZETA_GRID)), np.nan)
    points: dict[tuple[int, int], np.ndarray] = {}

    def cost(i: int, j: int) -> float:
        if np.isnan(costs[i, j]):
            costs[i, j], points[(i, j)] = prob.grid_cost(float(k1_values[i]), ZETA_GRID[j])
        return float(costs[i, j])

    j = len(ZETA_GRID) // 2
    for i in range(k1_values.size):
        cost(i, j)
    best = None
    while best != grid_argmin(costs):
        best = grid_argmin(costs)
        i, j = best
        for di in (-1, 1):
            if 0 <= i + di < k1_values.size:
                cost(i + di, j)
        for jj in range(len(ZETA_GRID)):
            cost(i, jj)
    i, j = best
    if not np.isfinite(costs[i, j]):
        return (np.inf, None, -1)
    log_k1 = parabola_vertex(np.log(k1_values), costs[:, j], i)
    log_zeta = parabola_vertex(np.log(ZETA_GRID), costs[i, :], j)
    start = prob.point(float(np.exp(log_k1)), float(np.exp(log_zeta)),
                       prob.scale(points[(i, j)]))
    return (float(costs[i, j]), start, int(i))


def _solve(prob: EnvelopeProblem, p_start, bounds, xtol):
    lo, hi, xs = bounds
    p_start = np.clip(p_start, np.add(lo, 1e-9), np.subtract(hi, 1e-9))
    return scipy.optimize.least_squares(
        prob.residuals, p_start, bounds=(lo, hi), x_scale=xs, diff_step=1e-6,
        method="trf", xtol=xtol, ftol=FTOL, max_nfev=200)


def _with_ends(prob: EnvelopeProblem, sol, bounds, fit: K1Fit) -> K1Fit:
    """The run-up and run-down fitted apart, and their agreement."""
    fits = {}
    for j, seg in enumerate(prob.segs):
        f = segment_fit(prob, sol.x, j, bounds, fit.budget.get("_d_theta", {}),
                        joint=(sol.jac, sol.fun))
        if f is not None:
            fits[seg.name] = f
    ends: dict[str, object] = {}
    shared = fit.budget.get("shared", 0.0)
    for name, f in fits.items():
        half = Z95 * float(np.hypot(f.log_std, shared))
        ends[name] = (f.k1_n_per_m, f.k1_n_per_m * np.exp(-half), f.k1_n_per_m * np.exp(half))
    if "up" in fits and "down" in fits:
        ends["z"] = ends_agreement(fits["up"], fits["down"])
    return replace(fit, ends=ends)


def _rebuild_drive(prob: EnvelopeProblem, p) -> None:
    """Replace each span's drive by the tracked one plus the phase correction
    that makes the model's response phase match the measured drum's (:mod:`.phase`)."""
    k1, c1 = float(np.exp(p[0])), float(np.exp(p[1]))
    dt = prob.dt
    for j, s in enumerate(prob.segs):
        sl = slice(s.i0, s.i1)
        th, w, dw = prob.drive[j]
        sim = prob.as_measured(simulate_drum_accel(prob.machine, k1, c1, th, w, dw, dt))
        c = phase_correction(prob.meas[sl], sim, prob.valid[sl], th, 1.0 / dt, prob.sigma_s)
        prob.drive[j] = corrected_drive(th, w, dw, c, dt)
    prob._force.clear()
    prob._basis.clear()
    prob._env_cache.clear()


def _empirical_inflation(e: np.ndarray, prob: EnvelopeProblem) -> float:
    """``1 + 2 sum w_l rho_l`` from the residuals themselves (Bartlett taper over
    a few kernel widths): catches correlated misfit beyond the low-passed noise."""
    max_lag = int(np.ceil(6.0 * SIGMA_S / FRAME_S))
    num = np.zeros(max_lag + 1)
    den = 0.0
    start = 0
    for j in prob.active:
        m = prob.segs[j].idx.size
        x = e[start:start + m]
        start += m
        x = x - x.mean()
        for lag in range(min(max_lag, x.size - 1) + 1):
            num[lag] += float(np.dot(x[:x.size - lag], x[lag:]))
        den += float(np.dot(x, x))
    if den <= 0:
        return 1.0
    w = 1.0 - np.arange(max_lag + 1) / (max_lag + 1)
    return float(max(1.0, 1.0 + 2.0 * np.sum(w[1:] * num[1:] / den)))

"""Kalman filter and RTS smoother of the excitation.

State ``[theta, omega, domega/dt]`` (rad, rad/s, rad/s^2) under a white-jerk
model. The filter steps every ``step_frames`` frames (25 Hz for the tracker's
100 Hz frames): the speed's own bandwidth is a few hertz (a 3 s run-up), so a
finer step adds Python work, not information. Per step one vector
measurement: the lag-corrected pickup sample attached to the step
(``H = [0, 1, -delta]``, the sample's time offset ``delta`` from the step
folded in through ``domega/dt``) and the information-weighted mean of the drum
phase-rate readings of the step's frames (``H = [0, 1, -delta_mean]``, with
variance ``1 / sum(1 / var)``: the same information as stepping frame by
frame). Phase pulses, where given, are measurements of ``theta`` itself at
their instants (``H = [1, -delta, delta^2 / 2]``, each pulse to its nearest
step). The smoothed states are brought back onto the frames by cubic Hermite
interpolation (``theta`` with ``omega`` as its derivative, ``omega`` with
``domega/dt``), whose error for a 3 s run-up is below 1e-5 rad/s. Built on
filterpy 2.0 with ``F`` and ``H`` by hand and column-vector measurements (see
the project's library notes): the steps' measurements are stacked to one size
beforehand (:func:`stacked_measurements`) so that ``batch_filter`` runs the
whole pass; the RTS smoother is filterpy's, written over the forward pass's
arrays (:func:`rts_smooth`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.interpolate import CubicHermiteSpline
from scipy.linalg.lapack import dgesv

#: White-jerk spectral density ((rad/s^3)^2 / Hz): a raised-cosine run-up of
#: 264 rad/s in 3 s has jerk up to 150 rad/s^3 changing over ~1 s.
Q_JERK = 2.0e4
#: Frames per filter step, and per step where the speed changes slowly
#: (0.1 s at 100 Hz frames: the drum reading's own bandwidth is ~3 Hz).
STEP_FRAMES = 4
COARSE_STEP_FRAMES = 10


def transition(dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``F`` and the white-jerk ``Q / q`` for one filter step."""
    dt = float(dt_s)
    F = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    Q = np.array([
        [dt**5 / 20, dt**4 / 8, dt**3 / 6],
        [dt**4 / 8, dt**3 / 3, dt**2 / 2],
        [dt**3 / 6, dt**2 / 2, dt],
    ])
    return F, Q


def filter_steps(n_frames: int, slow: np.ndarray | None = None, fine: int = STEP_FRAMES,
                 coarse: int = COARSE_STEP_FRAMES) -> np.ndarray:
    """Frames at which the filter steps: every ``fine`` frames, every ``coarse``
    frames across stretches where ``slow`` holds for every frame (the speed
    barely changes, as in steady operation or with the vibrator off); the last
    frame always.

    Examples
    --------
    >>> import numpy as np
    >>> slow = np.r_[np.zeros(20, bool), np.ones(41, bool)]
    >>> filter_steps(61, slow, fine=4, coarse=10).tolist()
    [0, 4, 8, 12, 16, 20, 30, 40, 50, 60]
    """
    if n_frames <= 1:
        return np.zeros(1, np.int64)
    if slow is None:
        steps = np.arange(0, n_frames, max(1, fine))
        return steps if steps[-1] == n_frames - 1 else np.r_[steps, n_frames - 1]
    fast_before = np.concatenate([[0], np.cumsum(~np.asarray(slow, bool))])
    steps, f = [0], 0
    while f < n_frames - 1:
        g = f + coarse
        if g <= n_frames - 1 and fast_before[g + 1] == fast_before[f]:
            f = g
        else:
            f = min(f + fine, n_frames - 1)
        steps.append(f)
    return np.asarray(steps, np.int64)


def _nearest_step(frames: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Index of the filter step nearest to each frame."""
    mid = 0.5 * (steps[1:] + steps[:-1])
    return np.searchsorted(mid, frames, side="right")


def _drum_per_step(drum_omega, drum_var, n_frames, steps, dt_s):
    """Information-weighted drum reading, its variance and time offset per step."""
    n_steps = steps.size
    w_step = np.full(n_steps, np.nan)
    v_step = np.full(n_steps, np.inf)
    d_step = np.zeros(n_steps)
    if drum_omega is None:
        return w_step, v_step, d_step
    ok = np.isfinite(drum_omega) & np.isfinite(drum_var) & (drum_var > 0)
    info = np.where(ok, 1.0 / np.where(ok, drum_var, 1.0), 0.0)
    frame = np.arange(n_frames)
    k = _nearest_step(frame, steps)
    # reading at frame f precedes its step's time by (step - f) dt
    delta = (steps[k] - frame) * dt_s
    s_info = np.bincount(k, info, n_steps)
    s_w = np.bincount(k, info * np.where(ok, drum_omega, 0.0), n_steps)
    s_d = np.bincount(k, info * delta, n_steps)
    have = s_info > 0
    w_step[have] = s_w[have] / s_info[have]
    v_step[have] = 1.0 / s_info[have]
    d_step[have] = s_d[have] / s_info[have]
    return w_step, v_step, d_step


#: Prior variance of the initial phase when pulses fix it (rad^2): uninformative.
THETA_FREE_VAR = 1.0e6


@dataclass(frozen=True)
class PhaseMeasurements:
    """Shaft angles at known instants, for :func:`smooth_speed`.

    ``frame`` (m,) the nearest frame of each instant, ``delta_s`` by how much the
    instant precedes that frame (s), ``theta_rad`` the angle, ``var_rad2`` its
    variance; ``theta_start_rad`` a guess of the angle at frame 0.
    """

    frame: np.ndarray
    delta_s: np.ndarray
    theta_rad: np.ndarray
    var_rad2: np.ndarray
    theta_start_rad: float


def _phase_rows(phase: PhaseMeasurements | None, steps: np.ndarray, dt_s: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The phase measurements as rows: step, ``H`` row, value, variance."""
    if phase is None or phase.frame.size == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    k = _nearest_step(np.asarray(phase.frame), steps)
    delta = np.asarray(phase.delta_s, float) + (steps[k] - np.asarray(phase.frame)) * dt_s
    # theta at t_step - delta, to second order in delta
    H = np.stack([np.ones_like(delta), -delta, 0.5 * delta * delta], axis=1)
    return k, H, np.asarray(phase.theta_rad, float), np.asarray(phase.var_rad2, float)


def _speed_rows(step: np.ndarray, delta_s: np.ndarray, omega: np.ndarray, var: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Speed readings ``omega(t_step - delta)`` as rows: step, ``H``, value, variance."""
    H = np.zeros((step.size, 3))
    H[:, 1], H[:, 2] = 1.0, -delta_s
    return step, H, omega, var


def rts_smooth(xs: np.ndarray, ps: np.ndarray, pps: np.ndarray, Fs: list
               ) -> tuple[np.ndarray, np.ndarray]:
    """filterpy's ``KalmanFilter.rts_smoother`` over the forward pass's arrays.

    The same equations in the same floating-point operations, with what does
    not depend on the backward recursion taken out of it: the smoother's
    ``F P F' + Q`` at step ``k`` is the forward pass's prior at ``k + 1``
    (the same products of the same operands, so the same bits), all of them
    are inverted in one call, and the gains ``P F' inv(F P F' + Q)`` and the
    predictions ``F x`` are formed for all steps at once. Only the two
    backward updates are left per step.

    Parameters
    ----------
    xs, ps : ndarray (n, 3, 1), (n, 3, 3)
        Filtered states and covariances (``batch_filter``'s means and covariances).
    pps : ndarray (n, 3, 3)
        The forward pass's prior covariances (``batch_filter``'s predictions).
    Fs : list of ndarray (3, 3)
        The transition into each step (``Fs[k]`` from step ``k - 1`` to ``k``).

    Returns
    -------
    x, P : ndarray (n, 3, 1), (n, 3, 3)
        Smoothed states and covariances, as ``rts_smoother`` returns them.
    """
    x, P = xs.copy(), ps.copy()
    if xs.shape[0] < 2:
        return x, P
    F = np.stack(Fs[1:])
    prior = pps[1:]
    gain = np.matmul(np.matmul(ps[:-1], F.transpose(0, 2, 1)), np.linalg.inv(prior))
    predicted = np.matmul(F, xs[:-1])
    for k in range(xs.shape[0] - 2, -1, -1):
        g = gain[k]
        x[k] += np.dot(g, x[k + 1] - predicted[k])
        P[k] += np.dot(np.dot(g, P[k + 1] - prior[k]), g.T)
    return x, P


def _lapack_inverse(dim: int):
    """An inverse for filterpy's ``KalmanFilter.inv`` hook (the innovation
    covariance's, once per update): LAPACK's ``gesv`` against the identity,
    the solve ``numpy.linalg.inv`` makes, without its per-call checks and
    error-state set-up (a quarter of its cost on a 3 x 3 matrix)."""
    eye = np.eye(dim)

    def inverse(a: np.ndarray) -> np.ndarray:
        _, _, a_inv, info = dgesv(a, eye)
        if info > 0:
            raise np.linalg.LinAlgError("Singular matrix")
        return a_inv

    return inverse


def stacked_measurements(n_steps: int, *groups) -> tuple[list, np.ndarray, np.ndarray]:
    """Each step's measurement rows stacked to one ``dim_z`` for all steps.

    ``groups`` are (step, H, z, var) row sets, kept in their order within a
    step. A step with fewer rows is padded with rows ``H = 0``, ``z = 0``,
    ``R = 1``: they carry no information (the gain's column for them is
    zero), so the update is that of the step's own rows.

    Returns
    -------
    zs : list
        Per step ``(dim_z, 1)`` values (column vectors, see the library
        notes), None for a step without measurements.
    Hs, Rs : ndarray (n_steps, dim_z, 3), (n_steps, dim_z, dim_z)
    """
    step = np.concatenate([g[0] for g in groups]).astype(np.int64)
    H = np.concatenate([g[1] for g in groups])
    z = np.concatenate([g[2] for g in groups])
    var = np.concatenate([g[3] for g in groups])
    order = np.argsort(step, kind="stable")
    step, H, z, var = step[order], H[order], z[order], var[order]
    count = np.bincount(step, minlength=n_steps)
    dim_z = max(1, int(count.max(initial=0)))
    slot = np.arange(step.size) - np.repeat(np.cumsum(count) - count, count)
    Hs = np.zeros((n_steps, dim_z, 3))
    Zs = np.zeros((n_steps, dim_z, 1))
    Rs = np.broadcast_to(np.eye(dim_z), (n_steps, dim_z, dim_z)).copy()
    Hs[step, slot] = H
    Zs[step, slot, 0] = z
    Rs[step, slot, slot] = var
    zs = list(Zs)
    for m in np.flatnonzero(count == 0):
        zs[m] = None
    return zs, Hs, Rs


def smooth_speed(
    n_frames: int,
    dt_s: float,
    pickup_frame: np.ndarray,
    pickup_delta_s: np.ndarray,
    pickup_omega: np.ndarray,
    pickup_var: np.ndarray,
    drum_omega: np.ndarray | None,
    drum_var: np.ndarray | None,
    omega0: float,
    q_jerk: float = Q_JERK,
    step_frames: int = STEP_FRAMES,
    steps: np.ndarray | None = None,
    phase: PhaseMeasurements | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Forward filter and RTS smoother, results on the frames.

    Parameters
    ----------
    n_frames : int
    dt_s : float
        Frame step (s).
    pickup_frame, pickup_delta_s, pickup_omega, pickup_var : ndarray (m,)
        Per pickup sample: its frame, the time by which the (lag-corrected)
        reading precedes the frame (s), the reading (rad/s), its variance.
    drum_omega, drum_var : ndarray (n_frames,) or None
        Drum phase-rate readings (rad/s; NaN where none) and variances.
    omega0 : float
        Initial speed guess (rad/s).
    q_jerk : float
        White-jerk spectral density ((rad/s^3)^2/Hz).
    step_frames : int
        Frames per filter step when ``steps`` is not given.
    steps : ndarray of int, optional
        The frames the filter steps at (increasing, from 0 to ``n_frames - 1``;
        :func:`filter_steps`).
    phase : PhaseMeasurements, optional
        Shaft angles at known instants (the phase pulse); the initial ``theta``
        is then free (its variance large) instead of pinned at 0.

    Returns
    -------
    x : ndarray (n_frames, 3)
        Smoothed ``[theta, omega, domega/dt]``; ``theta`` starts near 0.
    P : ndarray (n_frames, 3, 3)
        Smoothed covariances (linear between filter steps).

    Examples
    --------
    A speed ramp of 10 rad/s^2 read by a noiseless 20 Hz pickup:

    >>> import numpy as np
    >>> t = np.arange(0, 4, 0.05)
    >>> frame = np.rint(t / 0.01).astype(int)
    >>> x, P = smooth_speed(401, 0.01, frame, np.zeros(t.size), 100 + 10 * t,
    ...                     np.full(t.size, 1e-4), None, None, 100.0)
    >>> round(float(x[200, 1]), 3), round(float(x[200, 2]), 2)
    (120.0, 10.0)
    """
    steps = filter_steps(n_frames, None, step_frames) if steps is None else np.asarray(steps)
    n_steps = steps.size
    t_step = steps * dt_s
    h_step = np.diff(t_step, prepend=0.0)
    # one F and one Q per distinct step length, shared by the steps of that length
    lengths, which = np.unique(h_step[1:], return_inverse=True)
    trans = [transition(h) for h in lengths]
    F_of = [F for F, _ in trans]
    Q_of = [q_jerk * Q for _, Q in trans]
    Fs = [np.eye(3)] + [F_of[i] for i in which.tolist()]
    Qs = [np.zeros((3, 3))] + [Q_of[i] for i in which.tolist()]
    # each pickup sample to its nearest step, its offset re-measured from it
    pickup_frame = np.asarray(pickup_frame)
    pk_step = _nearest_step(pickup_frame, steps)
    pk_delta = np.asarray(pickup_delta_s, float) + (steps[pk_step] - pickup_frame) * dt_s
    dw, dv, dd = _drum_per_step(drum_omega, drum_var, n_frames, steps, dt_s)
    drum = np.flatnonzero(np.isfinite(dw) & np.isfinite(dv))
    zs, Hs, Rs = stacked_measurements(
        n_steps,
        _speed_rows(pk_step, pk_delta, np.asarray(pickup_omega, float),
                    np.asarray(pickup_var, float)),
        _speed_rows(drum, dd[drum], dw[drum], dv[drum]),
        _phase_rows(phase, steps, dt_s))
    kf = KalmanFilter(dim_x=3, dim_z=Hs.shape[1])
    kf.inv = _lapack_inverse(Hs.shape[1])
    theta0 = 0.0 if phase is None else phase.theta_start_rad
    kf.x = np.array([[theta0], [float(omega0)], [0.0]])
    kf.P = np.diag([1e-12 if phase is None else THETA_FREE_VAR, 50.0**2, 200.0**2])
    # the first step's predict is the identity (F = I, Q = 0)
    Xs, Ps, _, Pps = kf.batch_filter(zs, Fs=Fs, Qs=Qs, Hs=Hs, Rs=Rs)
    xs, ps_ = rts_smooth(Xs, Ps, Pps, Fs)
    xs = xs[:, :, 0]
    if n_steps == n_frames or n_steps < 2:
        return xs[:n_frames], ps_[:n_frames]
    t_frame = np.arange(n_frames) * dt_s
    x = np.empty((n_frames, 3))
    x[:, 0] = CubicHermiteSpline(t_step, xs[:, 0], xs[:, 1])(t_frame)
    x[:, 1] = CubicHermiteSpline(t_step, xs[:, 1], xs[:, 2])(t_frame)
    x[:, 2] = np.interp(t_frame, t_step, xs[:, 2])
    P = np.empty((n_frames, 3, 3))
    for i in range(3):
        for j in range(3):
            P[:, i, j] = np.interp(t_frame, t_step, ps_[:, i, j])
    return x, P

"""The eccentric phase pulse's delay, measured from a recording's sweeps.

A pulse pickup and its logger stamp the pulse late (0 to about 1 ms), and at
42 Hz 1 ms is 15 degrees of the force's phase: enough to move a pulse-evidence
``k1`` by tens of percent on soft soil. The sweep fit works on envelope
magnitudes, which no pulse timing touches; it fixes ``c1`` and the amplitude
scale, and at each steady point the drum's amplitude then gives ``k1``
without any phase (the stiffness track's amplitude evidence). The model's drum
displacement at that ``k1`` and ``c1`` has a phase; the pulse-referenced
measurement leads it by ``omega d``. So each steady point of a sound sweep
pass measures ``d``; their median per pass and the passes' weighted mean per
recording is the delay the pulse evidence of every pass then takes off.

What this measures is the pulse's delay together with whatever else turns the
drum's phase against the model: the drum sensor's phase response (a low-pass
below its cut-off acts as a delay) and a soil damping that is not viscous (its
``c1`` at the operating speed differs from the sweep's). The data cannot tell
these apart from the amplitudes alone; the steady points' delay is therefore
read twice, under the viscous law and under a frequency-independent loss
(:mod:`.damping_law`), and the latency's floor (a pulse is never stamped
early) picks what the two readings allow (:func:`.damping_law.delay_posterior`).
The recording gets one warning that says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.model import drum_dynamic_stiffness

from .adequacy import MODEL_FLOOR
from .damping_law import delay_posterior
from .track import branch_of, solve_points

#: Least usable points of a pass for its delay.
MIN_POINTS = 10
#: Relative step of the sensitivities to ``c1`` and the scale.
FD = 1e-4

__all__ = ["PulseDelay", "pass_delay", "recording_delay"]


@dataclass(frozen=True)
class PulseDelay:
    """A delay estimate (s), its 1-sigma (s) and the passes behind it;
    ``hysteretic_s`` the same points' delay under a frequency-independent
    loss, and ``viscous_excluded`` whether the latency's floor rules the
    dashpot out (:func:`.damping_law.delay_posterior`)."""

    delay_s: float
    std_s: float
    n_passes: int
    hysteretic_s: float = float("nan")  # the other law's reading (the loss factor's)
    viscous_s: float = float("nan")
    viscous_excluded: bool = False


def _point_delays(machine, pts, basis, c1, scale: float) -> np.ndarray:
    """The delay each point says (s): the measured phase against the model's at
    the ``k1`` the point's amplitude gives (the track's amplitude evidence,
    :func:`.track.solve_points`)."""
    w, x1 = pts.omega_rad_s, pts.x1_m
    d = drum_dynamic_stiffness(machine, w)
    k1, _ = solve_points(machine, w, x1, scale, c1, branch_of(machine, pts, basis), False)
    with np.errstate(divide="ignore", invalid="ignore"):
        model = scale * machine.m0r_kgm * w**2 / (k1 + 1j * w * c1 + d)
        return np.angle(x1 / model) / w


def pass_delay(machine, pts, basis) -> PulseDelay | None:
    """The delay one sweep pass's steady points say, with its 1-sigma: their
    scatter over the independent stretches, and the sweep fit's uncertainty of
    ``c1`` and the scale (``basis.cov``) propagated; None with too few points."""
    ok = pts.usable & ~pts.lifted & np.isfinite(pts.x1_m)
    if np.count_nonzero(ok) < MIN_POINTS:
        return None
    c1, s, w = float(basis.c1_ns_per_m), float(basis.scale), pts.omega_rad_s
    d = _point_delays(machine, pts, basis, basis.c1_at(w), s)[ok]
    other = basis.other_law(machine, w)  # None: the sweeps decided the law
    d_h = d if other is None else _point_delays(machine, pts, basis, *other)[ok]
    d, d_h = d[np.isfinite(d)], d_h[np.isfinite(d_h)]
    if d.size < MIN_POINTS or d_h.size < MIN_POINTS:
        return None
    mid = float(np.median(d))
    mad = 1.4826 * float(np.median(np.abs(d - mid)))
    step = float(np.median(np.diff(pts.t_s))) if pts.t_s.size > 1 else pts.resolution_s
    n_eff = max(1.0, d.size * step / max(pts.resolution_s, step))
    g = []
    for c, sc in ((c1 * (1 + FD), s), (c1, s * (1 + FD))):
        dd = _point_delays(machine, pts, basis, basis.c1_at(w, c), sc)[ok]
        g.append((float(np.nanmedian(dd)) - mid) / FD)
    g = np.array(g)
    w_op = float(np.median(pts.omega_rad_s[ok]))
    # the model floor in phase (as in amplitude, MODEL_FLOOR) is the same at
    # every point: not averaged away
    var = mad**2 / n_eff + float(g @ np.asarray(basis.cov, float) @ g) + (MODEL_FLOOR / w_op) ** 2
    if np.isfinite(pts.phase_std_rad):
        var += (float(pts.phase_std_rad) / w_op) ** 2 / n_eff
    return PulseDelay(mid, math.sqrt(var), 1, hysteretic_s=float(np.median(d_h)), viscous_s=mid)


def recording_delay(estimates: list[PulseDelay], floor_s: float | None = None) \
        -> PulseDelay | None:
    """The passes' delays pooled: their inverse-variance mean, with the larger
    of its own 1-sigma and the passes' spread over ``sqrt(n)`` (the delay is
    the recording's, so passes that disagree say the model leaves something out).
    With ``floor_s`` (the least latency, s), the delay is the one the two
    damping laws' readings and that floor allow together
    (:func:`.damping_law.delay_posterior`); without, the viscous reading."""
    est = [e for e in estimates if e is not None and np.isfinite(e.delay_s)
           and e.std_s > 0]
    if not est:
        return None
    d = np.array([e.delay_s for e in est])
    w = 1.0 / np.array([e.std_s for e in est]) ** 2
    mean = float(np.sum(w * d) / np.sum(w))
    sd = math.sqrt(1.0 / float(np.sum(w)))
    if d.size > 1:
        sd = max(sd, float(np.std(d, ddof=1)) / math.sqrt(d.size))
    d_h = np.array([e.hysteretic_s for e in est])
    hyst = float(np.sum(w * d_h) / np.sum(w)) if np.all(np.isfinite(d_h)) else math.nan
    if floor_s is None or not math.isfinite(hyst):
        return PulseDelay(mean, sd, len(est), hyst, mean)
    m, s, excluded = delay_posterior(mean, hyst, sd, floor_s)
    return PulseDelay(m, s, len(est), hyst, mean, excluded)

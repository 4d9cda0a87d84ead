"""Where the sweep and the track measure the same soil: their disagreement
carried into the track's interval.

Just after the run-up and just before the run-down, the track's points and
the sweep's own ``k1`` (``k1_up_*``, ``k1_down_*``, each end fitted alone)
stand on the same soil. Above resonance the track reads the drum's amplitude
at the operating speed, the sweep its shape through resonance: what acts on
one and not the other shows as their disagreement. Three causes are
confounded there, and the data cannot tell them apart: a sensor chain
that is not flat (a drum sensor's mount resonance, a logger's low-pass: the
gain at the operating speed differs from the gain through resonance, which
the sweep's scale absorbs), a delay of the phase pulse (the force's phase),
and the soil's damping law (a viscous ``c1`` fixed on the sweep, carried to
another frequency).

First order: an end's disagreement ``d = log(k1_track / k1_sweep)`` beyond
:data:`ENDS_Z` of their combined standard deviation (what the two do not
share: each one's own scatter, the sweep fit's ``c1`` and scale as the track
carries them, and each machine tolerance by the difference of its shifts of
the two; the file's tolerances move both, mostly alike) is read as a relative
error ``delta = d / g`` of the drum's response, ``g`` the track's sensitivity
``|d log k1 / d log X1|`` at that end; every point then carries
``g_i |delta|`` (its own sensitivity) as a shared term of its interval, never
divided by the number of points. The larger end's ``delta`` is taken. A
pulse track is compared with the whole span the sweep's damping law leaves
its ``k1`` (``k1_loss_factor_n_per_m`` to ``k1_n_per_m``,
:mod:`.damping_law`): the pulse measures the damping the sweep assumes.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pipeline.model.priors import widened_high

from ..model.priors import Z95
from ..results.fit import StiffnessTrack
from .track import weak_flags

#: Points of the track's end compared with the sweep's end (0.1 s apart: the
#: first and last second of the track, about three independent points).
END_POINTS = 10
#: Fewest points with a value an end needs.
MIN_END_POINTS = 5
#: Disagreement, in the combined standard deviation, beyond which it is
#: carried (the two-sided 95 % of the combined intervals).
ENDS_Z = Z95


def _end(track: StiffnessTrack, which: str, k1_shift: dict):
    """``(log k1, sd, sensitivity)`` of the track at its first (``up``) or last
    (``down``) points with a value, None with too few. ``sd`` is what the
    track's end and the sweep do not share: the points' own scatter averaged,
    the sweep fit's ``c1`` and scale, and the machine file's tolerances by the
    difference of their shifts of the two (``k1_shift``: the sweep's)."""
    have = np.flatnonzero(np.isfinite(track.k1_n_per_m))
    idx = have[:END_POINTS] if which == "up" else have[-END_POINTS:]
    if idx.size < MIN_END_POINTS or track.k1_sensitivity is None:
        return None
    n_eff = max(1.0, idx.size * 0.1 / max(track.resolution_s, 0.1))
    machine = sum((track.machine_shift[k][idx] ** 2 for k in track.machine_shift),
                  np.zeros(idx.size))
    fit_var = np.clip(track.k1_rel_std_shared[idx] ** 2 - machine, 0.0, None)
    apart = sum((float(np.median(v[idx])) - float(k1_shift.get(k, 0.0))) ** 2
                for k, v in track.machine_shift.items())
    var = (float(np.median(track.k1_rel_std_pass[idx])) ** 2 / n_eff
           + float(np.median(fit_var)) + apart)
    return (float(np.median(np.log(track.k1_n_per_m[idx]))), math.sqrt(var),
            float(np.median(track.k1_sensitivity[idx])))


def _sweep_end(row: dict, which: str):
    """``(log k1, sd)`` of the sweep's end fitted alone from its row, without
    the shared part (sensors, machine) its interval adds; None when not fitted."""
    k, lo, hi = (float(row.get(f"k1_{which}_{c}", math.nan))
                 for c in ("n_per_m", "low_n_per_m", "high_n_per_m"))
    if not (np.isfinite(k) and k > 0 and np.isfinite(lo) and lo > 0 and hi > lo):
        return None
    shared = float(row.get("k1_rel_std_shared", math.nan))
    sd = math.log(hi / lo) / (2.0 * Z95)
    own = math.sqrt(max(sd * sd - shared * shared, 0.0)) if np.isfinite(shared) else sd
    return math.log(k), own


def _law_span(track: StiffnessTrack, row: dict) -> float:
    """``log(k1_loss_factor / k1)`` of the pass's sweep where the track is the
    pulse's (which does not share the sweep's damping law), else 0."""
    k = float(row.get("k1_n_per_m", math.nan))
    k_loss = float(row.get("k1_loss_factor_n_per_m", math.nan))
    if track.evidence != "pulse" or not (k > 0 and k_loss > 0) \
            or row.get("damping_law") in ("viscous", "loss_factor"):
        return 0.0
    return math.log(k_loss / k)


def ends_disagreement(track: StiffnessTrack, row: dict, k1_shift: dict) -> dict[str, float]:
    """The largest disagreement of the track's ends with the sweep's.

    Parameters
    ----------
    track : StiffnessTrack
        On the pass's own sweep fit.
    row : dict
        The pass's row: ``k1_up_*``, ``k1_down_*``, ``k1_rel_std_shared``.
    k1_shift : dict
        ``key -> d log k1`` of the sweep fit under each machine tolerance.

    Returns
    -------
    dict
        ``z``: the largest ``|d|`` over its combined standard deviation (NaN
        when no end compares); ``delta``: the relative response error it
        implies, 0 unless that ``z`` exceeds :data:`ENDS_Z`; ``d``: that end's
        log disagreement; ``end``: ``up`` or ``down``.
    """
    out = {"z": math.nan, "delta": 0.0, "d": math.nan, "end": ""}
    law = _law_span(track, row)
    for which in ("up", "down"):
        t, s = _end(track, which, k1_shift), _sweep_end(row, which)
        if t is None or s is None:
            continue
        d = t[0] - s[0]
        # a pulse track measures the soil's damping where a sweep's end
        # carries a dashpot: the sweep stands anywhere on its law's span
        lo, hi = min(law, 0.0), max(law, 0.0)
        d = d - lo if d < lo else d - hi if d > hi else 0.0
        z = abs(d) / max(math.hypot(t[1], s[1]), 1e-12)
        if not z <= out["z"]:  # the first, or a larger one (NaN compares False)
            out.update(z=z, d=d, end=which,
                       delta=abs(d) / max(t[2], 1e-9) if z > ENDS_Z else 0.0)
    return out


def with_systematic(track: StiffnessTrack, delta: float, machine) -> StiffnessTrack:
    """``track`` with ``g_i delta`` added to each point's shared 1-sigma and
    its interval widened to match (the upper bound with the vibrating mass's
    excess, :func:`pipeline.model.priors.widened_high`, and the damping law's
    brackets, as before)."""
    if not delta > 0 or track.k1_sensitivity is None:
        return track
    shared = np.hypot(track.k1_rel_std_shared, track.k1_sensitivity * delta)
    sd = np.hypot(track.k1_rel_std_pass, shared)
    logk = np.log(track.k1_n_per_m)
    high = widened_high(track.k1_n_per_m, np.exp(logk + Z95 * sd), machine)
    low = np.exp(logk - Z95 * sd)
    if track.k1_bracket_low is not None:  # the damping law's brackets, as before
        low, high = low * track.k1_bracket_low, high * track.k1_bracket_high
    return replace(track, k1_rel_std_shared=shared, k1_low_n_per_m=low,
                   k1_high_n_per_m=high, flag=weak_flags(track.flag, sd))


def ends_warning(found: dict[str, float]) -> str:
    """The pass's one warning, naming what the data cannot separate
    (``found["file"]``: the disagreement is the file's other passes')."""
    if found.get("file"):
        what = "the stiffness tracks and sweeps of the file's other passes disagree"
    else:
        where = "after the run-up" if found["end"] == "up" else "before the run-down"
        what = (f"the stiffness track just {where} and the sweep's own k1 disagree by "
                f"{100 * math.expm1(found['d']):+.1f} % ({found['z']:.1f} x their combined "
                "uncertainty)")
    return (what + ": a drum-sensor mount resonance or logger low-pass (not declared, or "
            "not as declared: drum_sensor_resonance_hz, logger_lowpass_hz), a phase-pulse "
            "delay, the soil's damping law and soil that differs between the resonance "
            "crossing and the steady part's end are confounded in the data; the track's "
            "intervals carry "
            f"it as a {100 * found['delta']:.2f} % response error (k1_track_systematic)")

"""Soft zones along a pass, and a track that disagrees with its pass.

A pass's ``k1`` is one number for the whole lane; a soft spot of a few metres
moves it by a few percent and hides inside its interval. The stiffness track
shows it: a run of points whose whole 95 % interval lies below the pass's own
level (the pass's ``k1`` and its interval, or, for a pass without one, the
track's median) is a located finding, from-to in the log's time, with its
depth. :func:`soft_zones` finds them; :func:`zone_warning` says one in words.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..results.fit import StiffnessTrack

#: Shortest zone (s): about two of the track's resolutions (0.3 s each), so a
#: single low point, within the track's own correlation, is not a finding.
MIN_ZONE_S = 0.6
#: Shallowest zone reported (relative to the pass's level): a zone within the
#: intervals' noise of the level is none.
MIN_DEPTH = 0.10


@dataclass(frozen=True)
class SoftZone:
    """A stretch of a pass below the pass's own level beyond both intervals.

    Attributes
    ----------
    t_start_s, t_end_s : float
        From-to in the log's time (s from its first sample): the first and
        last track points of the run.
    k1_min_n_per_m : float
        The track's lowest ``k1`` in the zone (N/m).
    level_n_per_m : float
        The pass's level it is measured against (N/m).
    depth : float
        ``k1_min / level - 1`` (negative).
    """

    t_start_s: float
    t_end_s: float
    k1_min_n_per_m: float
    level_n_per_m: float
    depth: float


def pass_level(row: dict, track: StiffnessTrack) -> tuple[float, float]:
    """The pass's level and the lower end of its interval (N/m): its ``k1``
    where it has one, else the track's median with the median of its lows."""
    k1, low = float(row.get("k1_n_per_m", math.nan)), float(row.get("k1_low_n_per_m", math.nan))
    if math.isfinite(k1) and math.isfinite(low):
        return k1, low
    have = np.isfinite(track.k1_n_per_m)
    if not have.any():
        return math.nan, math.nan
    return (float(np.median(track.k1_n_per_m[have])),
            float(np.median(track.k1_low_n_per_m[have])))


def soft_zones(track: StiffnessTrack, level: float, level_low: float) -> list[SoftZone]:
    """The runs of track points whose 95 % upper end lies below ``level_low``
    (the lower end of the pass's interval), at least :data:`MIN_ZONE_S` long
    and :data:`MIN_DEPTH` deep, in time order."""
    if not (math.isfinite(level) and math.isfinite(level_low) and level > 0):
        return []
    k, hi, t = track.k1_n_per_m, track.k1_high_n_per_m, np.asarray(track.t_s, float)
    below = np.isfinite(k) & np.isfinite(hi) & (hi < level_low)
    edges = np.diff(np.concatenate(([0], below.astype(np.int8), [0])))
    runs: list[list[int]] = []
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        if runs and t[a] - t[runs[-1][1] - 1] < MIN_ZONE_S:
            runs[-1][1] = b  # a brief rise inside one zone
        else:
            runs.append([a, b])
    out = []
    for a, b in runs:
        k_min = float(np.min(k[a:b]))
        depth = k_min / level - 1.0
        if t[b - 1] - t[a] >= MIN_ZONE_S - 1e-9 and -depth >= MIN_DEPTH:
            out.append(SoftZone(float(t[a]), float(t[b - 1]), k_min, level, depth))
    return out


def zone_warning(z: SoftZone) -> str:
    """A soft zone in words (no ``;``: readers split on it)."""
    return (f"soft zone from t={z.t_start_s:.1f} to {z.t_end_s:.1f} s of the log "
            f"({z.t_end_s - z.t_start_s:.1f} s): k1 down to {z.k1_min_n_per_m / 1e6:.1f} MN/m, "
            f"{100 * z.depth:+.0f} % of the pass's {z.level_n_per_m / 1e6:.1f} MN/m, beyond "
            "both intervals")


def track_disagreement(row: dict, track: StiffnessTrack) -> str | None:
    """A warning when the track's median and the pass's ``k1`` disagree beyond
    their intervals (the median's interval: the median of the points' ends),
    else None; None for a pass without a ``k1``."""
    k1, lo, hi = (float(row.get(k, math.nan)) for k in
                  ("k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m"))
    have = np.isfinite(track.k1_n_per_m)
    if not (math.isfinite(lo) and math.isfinite(hi)) or np.count_nonzero(have) < 10:
        return None
    t_mid = float(np.median(track.k1_n_per_m[have]))
    t_lo = float(np.median(track.k1_low_n_per_m[have]))
    t_hi = float(np.median(track.k1_high_n_per_m[have]))
    if t_hi >= lo and t_lo <= hi:
        return None
    return (f"the stiffness track (median {t_mid / 1e6:.1f} MN/m, 95 % {t_lo / 1e6:.1f} to "
            f"{t_hi / 1e6:.1f}) and the pass's k1 ({k1 / 1e6:.1f} MN/m, {lo / 1e6:.1f} to "
            f"{hi / 1e6:.1f}) disagree beyond their intervals: one of them misreads this pass")

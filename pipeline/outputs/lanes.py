"""Which passes rolled the same lane, and where along it the drum was.

A log of a lot holds its lanes one after the other: three lanes rolled three
times each read, in file order, as nine passes whose ``k1`` falls at each
lane change. The compaction of a lane is the curve of its own passes. Where
the log has position, the map stage's drum track (read only) gives each
pass's path; two passes are on one lane when most of the shorter path lies
within half a drum width of the other. Without position there are no lanes
and the passes stay in file order (None). Numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Share of a pass's path within half a drum width of another's that makes
#: them one lane (a lane change's S-curve or a short overlap stays below it).
SAME_LANE_SHARE = 0.6
#: Path points compared per pass (the drum track's grid thinned to these).
MAX_PATH_POINTS = 400


def pass_path(track, t_start_s: float, t_end_s: float) -> np.ndarray:
    """``(n, 2)`` drum-centre easting and northing (m) of the track in the window."""
    t = np.asarray(track.t_s, float)
    keep = (t >= t_start_s) & (t <= t_end_s)
    xy = np.column_stack([np.asarray(track.drum_e_m, float)[keep],
                          np.asarray(track.drum_n_m, float)[keep]])
    xy = xy[np.isfinite(xy).all(axis=1)]
    step = max(1, xy.shape[0] // MAX_PATH_POINTS)
    return xy[::step]


def _share_near(a: np.ndarray, b: np.ndarray, reach_m: float) -> float:
    """Share of the points of ``a`` within ``reach_m`` of a point of ``b``."""
    if a.size == 0 or b.size == 0:
        return 0.0
    d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1)
    return float(np.mean(d2.min(axis=1) <= reach_m**2))


def lanes_of(paths: Sequence[np.ndarray], drum_width_m: float) -> list[int | None]:
    """Lane number per path (1, 2, ... in order of first use; None: no path).

    Passes are joined when the shorter path lies mostly (:data:`SAME_LANE_SHARE`)
    within half a drum width of the other, and lanes are the joined groups.
    """
    n = len(paths)
    parent = list(range(n))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    reach = 0.5 * float(drum_width_m)
    for i in range(n):
        for j in range(i + 1, n):
            a, b = sorted((paths[i], paths[j]), key=len)
            if _share_near(a, b, reach) >= SAME_LANE_SHARE:
                parent[root(j)] = root(i)
    numbers: dict[int, int] = {}
    out: list[int | None] = []
    for i in range(n):
        if paths[i].shape[0] == 0:
            out.append(None)
            continue
        out.append(numbers.setdefault(root(i), len(numbers) + 1))
    return out


def pass_lanes(fr) -> list[int | None] | None:
    """The lane of each pass of ``fr`` (a ``FileResult``), or None without position."""
    lot = fr.lot_map
    if lot is None or not fr.passes:
        return None
    width = float(lot.drum_width_m)
    if not width > 0:
        return None
    paths = [pass_path(lot.track, p.window.t_start_s, p.window.t_end_s) for p in fr.passes]
    return lanes_of(paths, width)


def distance_along(track, t_s: np.ndarray, t_start_s: float) -> np.ndarray:
    """Metres the drum centre travelled from ``t_start_s`` to each of ``t_s``
    along the drum track (NaN outside the track)."""
    t = np.asarray(track.t_s, float)
    xy = np.column_stack([np.asarray(track.drum_e_m, float), np.asarray(track.drum_n_m, float)])
    ok = np.isfinite(xy).all(axis=1)
    t, xy = t[ok], xy[ok]
    if t.size < 2:
        return np.full(np.shape(t_s), np.nan)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    s0 = np.interp(t_start_s, t, s)
    tq = np.asarray(t_s, float)
    out = np.interp(tq, t, s) - s0
    return np.where((tq >= t[0]) & (tq <= t[-1]), out, np.nan)


def lane_groups(lanes: Sequence[int | None] | None, pass_nos: Sequence[int]
                ) -> list[tuple[int | None, list[int]]]:
    """``(lane, pass numbers)`` per lane in lane order; one group of every
    pass (lane None) without lanes."""
    if lanes is None:
        return [(None, list(pass_nos))]
    groups: dict[int | None, list[int]] = {}
    for lane, n in zip(lanes, pass_nos, strict=True):
        groups.setdefault(lane, []).append(n)
    return sorted(groups.items(), key=lambda kv: (kv[0] is None, kv[0] or 0))

"""What the drum measured over each cell: ``k1``, CMV, frequency, amplitude, mode.

Each time the footprint covered a cell (:class:`~.footprint.Hits`) while a
pass's vibrator ran (:func:`vibrating`) takes the values of that pass:

- ``k1`` and its 95 % interval from the pass's stiffness track
  (:class:`~pipeline.results.fit.StiffnessTrack`), interpolated in time between
  its points with a value (flags ``good``, ``weak``); a cell narrower than the
  drum thus carries the drum's value across its width. No value further than
  one track resolution from a point with one.
- A pass without a track (``track`` None) but with an ``ok`` fit gives its
  single ``k1`` over its steady window, marked ``k1_source = "pass"`` and
  named in a warning: the map is then the pass's mean, not the soil under
  each cell.
- CMV, frequency (track, else the pass's ``omega_op``) and drum amplitude
  (``a1_op_mm``) per pass.

Only coverages while a pass's vibrator ran are cell passes: a drive with the
vibration off (a lane change, the approach before the vibrator starts, a
transfer) compacts nothing and is not counted, so the strips at the lane
ends, which every drive crosses, read the passes of their lane, not every
drive of the log. The mode of every cell pass is thus ``vibratory``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .footprint import Hits

GOOD_FLAGS = ("good", "weak")


@dataclass(frozen=True)
class CellPasses:
    """One entry per cell and coverage, sorted by cell then time.

    Attributes
    ----------
    cell, coverage : ndarray of int
        Cell index and its coverage number (1 = the first time the drum
        covered the cell).
    drive : ndarray of int
        Drive (run of motion) of the coverage.
    pass_no : ndarray of int
        The analysis pass whose window holds the instant (0: none).
    t_s : ndarray
        When the drum centre passed the cell (s from time zero).
    k1_n_per_m, k1_low_n_per_m, k1_high_n_per_m : ndarray
        ``k1`` and 95 % interval (N/m); NaN without a value.
    k1_source : ndarray of str
        ``track``, ``pass`` (the pass's single value) or empty.
    cmv, omega_rad_s, a1_mm : ndarray
        CMV, excitation frequency (rad/s), drum amplitude (mm) of the pass.
    mode : ndarray of str
        ``vibratory`` (static drives are no cell passes).
    std_m : ndarray
        GNSS horizontal 1-sigma there (m).
    """

    cell: np.ndarray
    coverage: np.ndarray
    drive: np.ndarray
    pass_no: np.ndarray
    t_s: np.ndarray
    k1_n_per_m: np.ndarray
    k1_low_n_per_m: np.ndarray
    k1_high_n_per_m: np.ndarray
    k1_source: np.ndarray
    cmv: np.ndarray
    omega_rad_s: np.ndarray
    a1_mm: np.ndarray
    mode: np.ndarray
    std_m: np.ndarray


def _track_values(track, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """k1, low, high, omega of a track at times ``t`` (NaN where it has none)."""
    ok = np.isin(track.flag, GOOD_FLAGS) & np.isfinite(track.k1_n_per_m)
    nan = np.full(t.size, np.nan)
    if not ok.any():
        return nan, nan, nan, nan
    tt = track.t_s[ok]
    reach = max(float(track.resolution_s), float(np.median(np.diff(tt))) if tt.size > 1 else 0.0)
    pos = np.clip(np.searchsorted(tt, t), 1, max(tt.size - 1, 1))
    gap = np.minimum(np.abs(t - tt[pos - 1]), np.abs(t - tt[np.minimum(pos, tt.size - 1)]))
    near = gap <= reach
    vals = [np.where(near, np.interp(t, tt, v[ok]), np.nan) for v in
            (track.k1_n_per_m, track.k1_low_n_per_m, track.k1_high_n_per_m, track.omega_rad_s)]
    return tuple(vals)


def _row(result, key: str) -> float:
    v = result.row.get(key, np.nan)
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def vibrating(window) -> tuple[float, float]:
    """When the vibrator ran in a pass: from its run-up's start to its run-down's
    end (s); the pass window where a sub-window is missing. A pass window found
    from markers holds idle time on either side, with the vibration off."""
    start = window.run_up[0] if window.run_up is not None else window.t_start_s
    end = window.run_down[1] if window.run_down is not None else window.t_end_s
    return max(float(start), float(window.t_start_s)), min(float(end), float(window.t_end_s))


def attribute(hits: Hits, windows: Sequence, results: Sequence
              ) -> tuple[CellPasses, list[tuple[str, float | None]]]:
    """The values of each coverage, from the pass holding its instant.

    Parameters
    ----------
    hits : Hits
    windows : sequence of PassWindow
    results : sequence of PassResult
        In the same order as ``windows``.
    """
    n = hits.cell.size
    out = {k: np.full(n, np.nan) for k in ("k1", "low", "high", "cmv", "omega", "a1")}
    pass_no = np.zeros(n, dtype=np.int64)
    source = np.full(n, "", dtype=object)
    notes: list[tuple[str, float | None]] = []
    fallback = []
    for w, r in zip(windows, results, strict=True):
        a, b = vibrating(w)
        inside = (hits.t_s >= a) & (hits.t_s < b)
        if not inside.any():
            continue
        pass_no[inside] = w.index
        for key, col in (("cmv", "cmv"), ("omega", "omega_op_rad_s"), ("a1", "a1_op_mm")):
            out[key][inside] = _row(r, col)
        if r.track is not None:
            k1, lo, hi, om = _track_values(r.track, hits.t_s[inside])
            for key, v in (("k1", k1), ("low", lo), ("high", hi)):
                out[key][inside] = v
            out["omega"][inside] = np.where(np.isfinite(om), om, out["omega"][inside])
            source[inside] = np.where(np.isfinite(k1), "track", "")
        elif r.status == "ok" and np.isfinite(_row(r, "k1_n_per_m")):
            a, b = w.steady if w.steady is not None else (w.t_start_s, w.t_end_s)
            steady = inside & (hits.t_s >= a) & (hits.t_s < b)
            for key, col in (("k1", "k1_n_per_m"), ("low", "k1_low_n_per_m"),
                             ("high", "k1_high_n_per_m")):
                out[key][steady] = _row(r, col)
            source[steady] = "pass"
            fallback.append(w.index)
    if fallback:
        notes.append((f"no stiffness track for pass(es) {', '.join(map(str, fallback))}: "
                      "their cells carry the pass's single k1 over its steady part, not the "
                      "soil under each cell", None))
    # a drive with the vibration off is no pass over the cell
    rolled = np.flatnonzero(pass_no > 0)
    order = rolled[np.lexsort((hits.t_s[rolled], hits.cell[rolled]))]
    cell = hits.cell[order]
    first = np.r_[True, cell[1:] != cell[:-1]]
    start = np.maximum.accumulate(np.where(first, np.arange(cell.size), 0))
    mode = np.full(n, "vibratory", dtype=object)
    cp = CellPasses(cell, np.arange(cell.size) - start + 1, hits.drive[order], pass_no[order],
                    hits.t_s[order], out["k1"][order], out["low"][order], out["high"][order],
                    source[order], out["cmv"][order], out["omega"][order], out["a1"][order],
                    mode[order], hits.std_m[order])
    return cp, notes


def last_per_cell(cp: CellPasses) -> np.ndarray:
    """Index into ``cp`` of each cell's last coverage (cells in increasing order)."""
    if not cp.cell.size:
        return np.zeros(0, dtype=np.int64)
    return np.flatnonzero(np.r_[cp.cell[1:] != cp.cell[:-1], True])


def last_k1_per_cell(cp: CellPasses) -> np.ndarray:
    """Index into ``cp`` of each cell's last coverage with a ``k1``, -1 without
    (cells as :func:`last_per_cell`)."""
    last = last_per_cell(cp)
    has = np.isfinite(cp.k1_n_per_m)
    idx = np.where(has, np.arange(cp.cell.size), -1)
    # the latest index with a value, per cell run
    first = np.r_[True, cp.cell[1:] != cp.cell[:-1]]
    run_start = np.maximum.accumulate(np.where(first, np.arange(cp.cell.size), 0))
    best = np.maximum.accumulate(np.where(has, np.arange(cp.cell.size), -1))
    best = np.where(best >= run_start, best, -1)
    del idx
    return best[last]

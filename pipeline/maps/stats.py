"""Lot statistics: ``k1`` spread, target coverage, the lot's compaction curve.

Every share is of the mapped area (the cells the drum covered at least once),
each cell weighing its area; ``k1`` shares are of the cells with a ``k1``.
"""

from __future__ import annotations

import numpy as np

from .cells import CellPasses


def _pct(num: int, den: int) -> float | None:
    return None if den == 0 else 100.0 * num / den


def k1_spread(k1: np.ndarray) -> dict[str, float | None]:
    """Mean, SD (N/m) and coefficient of variation (%) of the finite values."""
    v = k1[np.isfinite(k1)]
    if not v.size:
        return {"k1_mean_n_per_m": None, "k1_sd_n_per_m": None, "k1_cv_pct": None}
    mean = float(v.mean())
    sd = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return {"k1_mean_n_per_m": mean, "k1_sd_n_per_m": sd, "k1_cv_pct": 100.0 * sd / mean}


def compaction_curve(cp: CellPasses) -> list[dict[str, float | int | None]]:
    """Mean ``k1`` over the cells at their n-th coverage, n = 1, 2, ...

    Each entry: ``coverage``, ``cells`` with a ``k1`` then, mean and SD (N/m),
    and the gain over the previous coverage's mean (%), computed over the
    cells that have both (so a coverage that reaches other cells does not
    read as a gain).
    """
    out = []
    prev: dict[int, float] = {}
    for c in range(1, int(cp.coverage.max(initial=0)) + 1):
        at = (cp.coverage == c) & np.isfinite(cp.k1_n_per_m)
        k1 = cp.k1_n_per_m[at]
        now = dict(zip(cp.cell[at].tolist(), k1.tolist(), strict=True))
        both = [k for k in now if k in prev]
        gain = (100.0 * (np.mean([now[k] for k in both]) / np.mean([prev[k] for k in both]) - 1)
                if both else None)
        out.append({"coverage": c, "cells": int(at.sum()),
                    "k1_mean_n_per_m": float(k1.mean()) if k1.size else None,
                    "k1_sd_n_per_m": float(k1.std(ddof=1)) if k1.size > 1 else None,
                    "gain_pct": None if gain is None else float(gain)})
        prev = now
    return out


def lot_statistics(pass_count: np.ndarray, k1_last: np.ndarray, cp: CellPasses,
                   cell_m: float, target_k1_n_per_m: float | None = None,
                   target_passes: int | None = None) -> dict[str, object]:
    """The statistics of one lot's map (``summary.json`` ``map`` entry).

    Parameters
    ----------
    pass_count, k1_last : ndarray
        Per mapped cell: coverages, and the last ``k1`` measured (N/m, NaN none).
    cp : CellPasses
    cell_m : float
        Cell size (m).
    target_k1_n_per_m : float, optional
        ``--target-k1``: the share of area at or above it is reported.
    target_passes : int, optional
        ``--target-passes``: the share of area with at least that many passes.
    """
    n = int(pass_count.size)
    has_k1 = np.isfinite(k1_last)
    stats: dict[str, object] = {
        "cell_m": float(cell_m),
        "cells": n,
        "area_m2": n * float(cell_m) ** 2,
        "cells_with_k1_pct": _pct(int(has_k1.sum()), n),
        **k1_spread(k1_last),
        "pass_count_max": int(pass_count.max(initial=0)),
        "area_pct_by_min_passes": {str(p): _pct(int((pass_count >= p).sum()), n)
                                   for p in range(1, int(pass_count.max(initial=0)) + 1)},
    }
    if target_passes is not None:
        stats["target_passes"] = int(target_passes)
        stats["area_at_target_passes_pct"] = _pct(int((pass_count >= target_passes).sum()), n)
    if target_k1_n_per_m is not None:
        stats["target_k1_n_per_m"] = float(target_k1_n_per_m)
        stats["area_at_target_k1_pct"] = _pct(
            int((k1_last[has_k1] >= target_k1_n_per_m).sum()), int(has_k1.sum()))
    stats["compaction_curve"] = compaction_curve(cp)
    return stats

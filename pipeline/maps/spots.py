"""Spot tests (LWD, plate) against the map: the cells' ``k1`` and a regression.

Each spot test lies in one cell of the lot's grid; its ``k1`` is the cell's
last ``k1``. The regression is ordinary least squares of the modulus on
``k1`` (all test types together, and per type with at least
:data:`MIN_POINTS`), with R² and the 95 % prediction interval of a new test
at a given ``k1``: ``t(0.975, n-2) s sqrt(1 + 1/n + (k - mean)^2 / Sxx)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from .projection import to_projected

MIN_POINTS = 3


@dataclass(frozen=True)
class SpotTests:
    """Spot tests as read: WGS84 position, type (``LWD``, ``plate``...), modulus (Pa)."""

    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    test_type: np.ndarray
    modulus_pa: np.ndarray
    source: str = ""


def _fit(k1: np.ndarray, e: np.ndarray) -> dict[str, object] | None:
    n = k1.size
    if n < MIN_POINTS or np.ptp(k1) <= 0:
        return None
    slope, intercept = np.polyfit(k1, e, 1)
    resid = e - (intercept + slope * k1)
    ss_res = float(resid @ resid)
    ss_tot = float(((e - e.mean()) ** 2).sum())
    s = np.sqrt(ss_res / (n - 2)) if n > 2 else float("nan")
    sxx = float(((k1 - k1.mean()) ** 2).sum())
    t = float(stats.t.ppf(0.975, n - 2)) if n > 2 else float("nan")
    return {"n": int(n), "slope_pa_per_n_per_m": float(slope), "intercept_pa": float(intercept),
            "r2": 1.0 - ss_res / ss_tot if ss_tot > 0 else None,
            "residual_sd_pa": float(s), "k1_mean_n_per_m": float(k1.mean()),
            "k1_sxx": sxx, "t_975": t}


def prediction_interval(fit: dict, k1: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Predicted modulus (Pa) at ``k1`` and its 95 % prediction interval."""
    k1 = np.asarray(k1, float)
    mid = fit["intercept_pa"] + fit["slope_pa_per_n_per_m"] * k1
    half = fit["t_975"] * fit["residual_sd_pa"] * np.sqrt(
        1 + 1 / fit["n"] + (k1 - fit["k1_mean_n_per_m"]) ** 2 / fit["k1_sxx"])
    return mid, mid - half, mid + half


def spot_regression(lot_map, spots: SpotTests) -> dict[str, object]:
    """The spot tests in the lot's cells, their cells' ``k1`` and the regressions.

    Returns a dict: ``points`` (per test: type, modulus, cell, k1 or None),
    ``all`` (the regression over every type, or None) and ``by_type``.
    """
    g = lot_map.grid
    e, n = to_projected(g.epsg, spots.latitude_deg, spots.longitude_deg)
    col = np.floor((e - g.e0_m) / g.cell_m).astype(np.int64)
    row = np.floor((n - g.n0_m) / g.cell_m).astype(np.int64)
    inside = (col >= 0) & (col < g.nx) & (row >= 0) & (row < g.ny)
    cell = np.where(inside, row * g.nx + col, -1)
    pos = np.searchsorted(lot_map.cell, cell)
    pos = np.clip(pos, 0, max(lot_map.cell.size - 1, 0))
    mapped = inside & (lot_map.cell[pos] == cell) if lot_map.cell.size else inside & False
    last = lot_map.last_value("k1_n_per_m")
    k1 = np.where(mapped, last[pos], np.nan)
    ok = np.isfinite(k1) & np.isfinite(spots.modulus_pa)
    points = [{"test_type": str(t), "modulus_pa": float(m), "easting_m": float(a),
               "northing_m": float(b), "cell_id": int(c) if mp else None,
               "k1_n_per_m": float(k) if np.isfinite(k) else None}
              for t, m, a, b, c, mp, k in zip(spots.test_type, spots.modulus_pa, e, n, cell,
                                              mapped, k1, strict=True)]
    by_type = {}
    for t in sorted(set(spots.test_type.tolist())):
        sel = ok & (spots.test_type == t)
        by_type[str(t)] = _fit(k1[sel], spots.modulus_pa[sel])
    return {"points": points, "matched": int(ok.sum()), "tests": int(spots.modulus_pa.size),
            "all": _fit(k1[ok], spots.modulus_pa[ok]), "by_type": by_type}

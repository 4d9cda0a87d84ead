"""A lot's statistics over its area, and its "roll again" list.

Every share is of the lot's area: the site cells whose centre lies inside the
lot's polygon, each weighing its area, rolled or not. A cell is *at target*
when it has the target's value (passes, the last ``k1``, the last modulus) at
or above the target; an unrolled cell, or one without a ``k1``, is not. The
"roll again" list gathers the cells that miss a target (or, without a pass
target, are not rolled at all) into connected areas (edge neighbours on the
grid), largest first.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..maps.footprint import SITE_ROW
from ..maps.projection import to_wgs84
from .lots import MAX_AREAS, Lot, _pct, _spread


def _lookup(ids: np.ndarray, site_ids: np.ndarray, values: np.ndarray, fill) -> np.ndarray:
    """``values`` of the site's cells at ``ids`` (``fill`` for cells not mapped)."""
    pos = np.clip(np.searchsorted(site_ids, ids), 0, max(site_ids.size - 1, 0))
    hit = site_ids[pos] == ids if site_ids.size else np.zeros(ids.size, bool)
    return np.where(hit, values[pos] if site_ids.size else fill, fill)


def _targets(lot: Lot, target_passes, target_k1) -> dict:
    """The lot's targets; its own win over the command line's."""
    return {"passes": lot.target_passes if lot.target_passes is not None else target_passes,
            "k1": lot.target_k1_n_per_m if lot.target_k1_n_per_m is not None else target_k1,
            "modulus": lot.target_modulus_mn_per_m2}


def lot_statistics(lot: Lot, ids: np.ndarray, cells: dict, epsg: int, cell_m: float,
                   curve: list, target_passes=None, target_k1=None) -> dict:
    """The statistics of one lot (``summary.json`` ``site.lots[]``).

    Parameters
    ----------
    lot : Lot
    ids : ndarray of int
        The lot's cells on the site grid (:func:`.lots.lot_cells`).
    cells : dict
        The site's cells (:class:`~.merge.SiteMap` ``cells``, id increasing).
    epsg : int
    cell_m : float
    curve : list of dict
        The lot's compaction curve (:func:`.merge.compaction_curves`).
    target_passes, target_k1 : optional
        The command line's targets.
    """
    site = np.asarray(cells["cell_id"], np.int64)

    def col(name):
        return np.asarray([np.nan if v is None else v for v in cells[name]], float)

    count = _lookup(ids, site, np.asarray(cells["pass_count"], np.int64), 0)
    k1 = _lookup(ids, site, col("k1_last_n_per_m"), np.nan)
    mod = _lookup(ids, site, col("modulus_last_mn_per_m2"), np.nan)
    tg = _targets(lot, target_passes, target_k1)
    n_max = int(count.max(initial=0))
    out = {
        "name": lot.name, "poisson_ratio": lot.poisson_ratio,
        "cells": int(ids.size), "area_m2": float(ids.size * cell_m ** 2),
        "polygon_area_m2": None,
        "rolled_area_pct": _pct(count > 0),
        "area_pct_by_min_passes": {str(p): _pct(count >= p) for p in range(1, n_max + 1)},
        "k1": _spread(k1, "n_per_m"), "modulus": _spread(mod, "mn_per_m2"),
        "targets": {"passes": tg["passes"], "k1_n_per_m": tg["k1"],
                    "modulus_mn_per_m2": tg["modulus"]},
        "compaction_curve": curve,
    }
    short = np.zeros(ids.size, bool)
    lacks = {}
    if tg["passes"] is not None:
        lacks["passes"] = count < tg["passes"]
        out["area_at_target_passes_pct"] = _pct(~lacks["passes"])
    if tg["k1"] is not None:
        with np.errstate(invalid="ignore"):
            lacks["k1"] = ~(k1 >= tg["k1"])
        out["area_at_target_k1_pct"] = _pct(~lacks["k1"])
    if tg["modulus"] is not None:
        with np.errstate(invalid="ignore"):
            lacks["modulus"] = ~(mod >= tg["modulus"])
        out["area_at_target_modulus_pct"] = _pct(~lacks["modulus"])
    if "passes" not in lacks:
        lacks["unrolled"] = count == 0
    for m in lacks.values():
        short |= m
    out["area_at_every_target_pct"] = _pct(~short)
    out["roll_again"], out["roll_again_areas"] = roll_again(
        ids, short, lacks, count, k1, mod, epsg, cell_m)
    return out


def roll_again(ids, short, lacks: dict, count, k1, mod, epsg: int, cell_m: float):
    """The connected areas of ``short`` cells, largest first (at most
    :data:`MAX_AREAS`), and how many there are in all."""
    if not short.any():
        return [], 0
    row, colm = ids // SITE_ROW, ids % SITE_ROW
    r0, c0 = row.min(), colm.min()
    grid = np.zeros((row.max() - r0 + 1, colm.max() - c0 + 1), bool)
    grid[row[short] - r0, colm[short] - c0] = True
    labels, n = ndimage.label(grid)
    lab = labels[row - r0, colm - c0]
    sizes = np.bincount(lab[short], minlength=n + 1)
    order = np.argsort(-sizes[1:], kind="stable")[:MAX_AREAS] + 1
    areas = []
    for k in order:
        sel = lab == k
        e = float(((colm[sel] + 0.5) * cell_m).mean())
        nn = float(((row[sel] + 0.5) * cell_m).mean())
        lat, lon = to_wgs84(epsg, np.array([e]), np.array([nn]))
        what = {}
        for name, m in lacks.items():
            hit = sel & m
            if not hit.any():
                continue
            if name in ("passes", "unrolled"):
                what[name] = {"cells": int(hit.sum()), "unrolled_cells": int((hit & (count == 0))
                                                                             .sum()),
                              "pass_count_min": int(count[hit].min())}
            else:
                v = (k1 if name == "k1" else mod)[hit]
                v = v[np.isfinite(v)]
                what[name] = {"cells": int(hit.sum()), "without_value_cells": int(
                    hit.sum() - v.size), "median": float(np.median(v)) if v.size else None}
        areas.append({"cells": int(sel.sum()), "area_m2": float(sel.sum() * cell_m ** 2),
                      "centre_easting_m": e, "centre_northing_m": nn,
                      "centre_latitude_deg": float(lat[0]), "centre_longitude_deg": float(lon[0]),
                      "lacks": what, "_cells": ids[sel]})  # for the map layer, not the summary
    return areas, int(n)

"""Lots (``--lot FILE``): their cells, their statistics over their area, what to roll again.

A lot file is GeoJSON (RFC 7946, WGS84 longitude and latitude): a
FeatureCollection of Polygon or MultiPolygon features, each a lot, with the
optional properties ``name``, ``target_passes``, ``target_k1_n_per_m``,
``target_modulus_mn_per_m2`` and ``poisson_ratio``. A lot's own targets win
over the command line's (``--target-passes``, ``--target-k1``).

Statistics are over the lot's AREA: every cell of the site grid whose centre
lies inside the polygon, rolled or not (an unrolled cell has 0 passes and no
``k1``, and counts as below every target). Cells lying in two lots belong to
the first in the file.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa
import shapely

from ..errors import InputError
from ..maps.footprint import SITE_ROW
from ..maps.projection import to_projected
from .modulus import DEFAULT_POISSON

#: Largest number of areas listed per lot in the "roll again" list (largest first).
MAX_AREAS = 50


@dataclass(frozen=True)
class Lot:
    """One lot: its name, outline (lon/lat, WGS84) and targets."""

    name: str
    geometry: object  # shapely (Multi)Polygon in WGS84 lon/lat
    target_passes: int | None = None
    target_k1_n_per_m: float | None = None
    target_modulus_mn_per_m2: float | None = None
    poisson_ratio: float = DEFAULT_POISSON
    extra: dict = field(default_factory=dict)


def _number(props: dict, key: str, where: tuple, integer: bool = False):
    v = props.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        raise InputError(where[0], f"{where[1]}: {key} = {v!r}: must be a number > 0")
    if integer and int(v) != v:
        raise InputError(where[0], f"{where[1]}: {key} = {v!r}: must be a whole number")
    return int(v) if integer else float(v)


def read_lots(path: str | os.PathLike) -> list[Lot]:
    """The lots of a GeoJSON lot file.

    Raises
    ------
    InputError
        The file cannot be read, is not GeoJSON, or a lot is not a polygon or
        has a bad property.
    """
    name = os.path.basename(os.fspath(path))
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except (OSError, ValueError) as err:
        raise InputError(name, f"cannot read the lot file: {err}") from None
    feats = doc.get("features") if isinstance(doc, dict) else None
    if isinstance(doc, dict) and doc.get("type") == "Feature":
        feats = [doc]
    if not isinstance(feats, list) or not feats:
        raise InputError(name, "not a GeoJSON FeatureCollection of lots")
    lots = []
    for i, f in enumerate(feats):
        props = (f.get("properties") or {}) if isinstance(f, dict) else {}
        where = (name, f"lot {i + 1}")
        try:
            geom = shapely.geometry.shape(f["geometry"])
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise InputError(where[0], f"{where[1]}: bad geometry: {err}") from None
        if geom.geom_type not in ("Polygon", "MultiPolygon") or geom.is_empty:
            raise InputError(where[0], f"{where[1]}: a lot is a Polygon or MultiPolygon, not {geom.geom_type}")
        nu = props.get("poisson_ratio", DEFAULT_POISSON)
        if isinstance(nu, bool) or not isinstance(nu, int | float) or not 0 <= nu < 0.5:
            raise InputError(where[0], f"{where[1]}: poisson_ratio = {nu!r}: must be in [0, 0.5)")
        lots.append(Lot(str(props.get("name") or f"lot {i + 1}"), shapely.make_valid(geom),
                        _number(props, "target_passes", where, integer=True),
                        _number(props, "target_k1_n_per_m", where),
                        _number(props, "target_modulus_mn_per_m2", where), float(nu)))
    names = [lot.name for lot in lots]
    if len(set(names)) != len(names):
        raise InputError(name, f"two lots share a name: {names}")
    return lots


def projected(lot: Lot, epsg: int):
    """The lot's outline in the site's UTM zone."""
    def tr(coords):
        lon, lat = np.asarray(coords, float).T[:2]
        e, n = to_projected(epsg, lat, lon)
        return np.column_stack([e, n])
    return shapely.transform(lot.geometry, tr)


def lot_cells(poly, cell_m: float) -> np.ndarray:
    """Site cell ids whose centre lies inside ``poly`` (projected), increasing."""
    x0, y0, x1, y1 = poly.bounds
    cols = np.arange(math.floor(x0 / cell_m), math.ceil(x1 / cell_m))
    rows = np.arange(math.floor(y0 / cell_m), math.ceil(y1 / cell_m))
    cc, rr = np.meshgrid(cols, rows)
    inside = shapely.contains_xy(poly, (cc + 0.5) * cell_m, (rr + 0.5) * cell_m)
    return np.sort((rr[inside] * SITE_ROW + cc[inside]).astype(np.int64))


def assigner(lots: list[Lot], epsg: int, cell_m: float):
    """The function giving each mapped cell its lot and Poisson ratio
    (:func:`pipeline.site.merge.site_map`), and each lot's cells."""
    polys = [projected(lot, epsg) for lot in lots]
    cells = [lot_cells(p, cell_m) for p in polys]

    def assign(cell_id: np.ndarray, _e, _n) -> pa.Table:
        lot = np.full(cell_id.size, -1)
        for k in range(len(lots) - 1, -1, -1):  # the first lot in the file wins
            lot[np.isin(cell_id, cells[k])] = k
        sel = lot >= 0
        return pa.table({"cell_id": pa.array(cell_id[sel], pa.int64()),
                         "lot": pa.array([lots[k].name for k in lot[sel]], pa.string()),
                         "nu": pa.array([lots[k].poisson_ratio for k in lot[sel]],
                                        pa.float64())})
    return assign, polys, cells


def _spread(v: np.ndarray, unit: str) -> dict[str, float | None]:
    v = v[np.isfinite(v)]
    keys = (f"mean_{unit}", f"sd_{unit}", "cv_pct")
    if not v.size:
        return dict.fromkeys(keys)
    mean = float(v.mean())
    sd = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return dict(zip(keys, (mean, sd, 100 * sd / mean if mean else None), strict=True))


def _pct(mask: np.ndarray) -> float | None:
    return 100.0 * float(mask.mean()) if mask.size else None

"""Writing the map files of a site with position (:mod:`.files` names them):
the cells as GeoParquet and GeoJSON, their cell-pass history as ``cells_ic.csv``
(:func:`pipeline.site.merge.write_ic_csv`) and, with ``--lot FILE``, the areas
to roll again as polygons.

Reached through the package (``outputs.map.geo``) only when a site has a map,
so shapely, pyproj and duckdb load with it.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import shapely

from ...maps import projection
from ...site import merge
from ..files import atomic_path, atomic_write_text
from .files import MAP_FILES, ROLL_AGAIN_FILE
from .tables import CELL_COLUMNS

SITE_ROW = 10**8  # as pipeline.maps.footprint.SITE_ROW (not imported: it loads scipy)
GEOJSON_DECIMALS = 8
GEOPARQUET_VERSION = "1.1.0"


def _corners(e: np.ndarray, n: np.ndarray, half: float) -> np.ndarray:
    """(cells, 5, 2) closed anticlockwise rings of squares around the centres."""
    de = np.array([-1, 1, 1, -1, -1]) * half
    dn = np.array([-1, -1, 1, 1, -1]) * half
    return np.stack([e[:, None] + de, n[:, None] + dn], axis=-1)


def _rings(site, wgs84: bool) -> np.ndarray:
    """The cells' rings in the site's zone, or in WGS84 lon/lat."""
    c = site.cells
    ring = _corners(np.asarray(c["easting_m"], float), np.asarray(c["northing_m"], float),
                    site.cell_m / 2)
    if wgs84 and ring.size:
        lat, lon = projection.to_wgs84(site.epsg, ring[..., 0], ring[..., 1])
        ring = np.stack([lon, lat], axis=-1)
    return ring


def write_geoparquet(path: str, site) -> None:
    """``cells.parquet``: GeoParquet 1.1 of the site's cells (:class:`SiteMap`)."""
    epsg = int(site.epsg)
    rings = _rings(site, False)
    geoms = shapely.polygons(rings)
    cells = site.cells
    table = pa.table({**{k: cells[k] for k in CELL_COLUMNS},
                      "geometry": pa.array(shapely.to_wkb(geoms), pa.binary())})
    bbox = [float(rings[..., 0].min()), float(rings[..., 1].min()),
            float(rings[..., 0].max()), float(rings[..., 1].max())]
    geo = {"version": GEOPARQUET_VERSION, "primary_column": "geometry",
           "columns": {"geometry": {"encoding": "WKB", "geometry_types": ["Polygon"],
                                    "crs": projection.crs(epsg).to_json_dict(), "bbox": bbox,
                                    "orientation": "counterclockwise"}}}
    table = table.replace_schema_metadata({b"geo": json.dumps(geo).encode()})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def _json_value(v: object) -> object:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list):
        return [_json_value(x) for x in v]
    return v


def geojson_text(site) -> str:
    """``cells.geojson``: the site's cells, RFC 7946."""
    rings = np.round(_rings(site, True), GEOJSON_DECIMALS)
    cells = site.cells
    feats = []
    for i, ring in enumerate(rings):
        props = {k: _json_value(cells[k][i]) for k in CELL_COLUMNS}
        feats.append({"type": "Feature", "properties": props,
                      "geometry": {"type": "Polygon", "coordinates": [ring.tolist()]}})
    bbox = ([float(rings[..., 0].min()), float(rings[..., 1].min()),
             float(rings[..., 0].max()), float(rings[..., 1].max())] if feats else None)
    doc = {"type": "FeatureCollection", "bbox": bbox, "features": feats}
    return json.dumps(doc, separators=(",", ":"), allow_nan=False) + "\n"


def write_site_files(out_dir: str, site, roll_again=()) -> list[str]:
    """The map files of ``site`` (:class:`~pipeline.site.merge.SiteMap`) into
    ``out_dir``, ``roll_again.geojson`` with ``roll_again``; returns their names."""
    write_geoparquet(os.path.join(out_dir, "cells.parquet"), site)
    atomic_write_text(os.path.join(out_dir, "cells.geojson"), geojson_text(site))
    merge.write_ic_csv(site, os.path.join(out_dir, "cells_ic.csv"))
    if not roll_again:
        return list(MAP_FILES)
    atomic_write_text(os.path.join(out_dir, ROLL_AGAIN_FILE), roll_again_text(site, roll_again))
    return [*MAP_FILES, ROLL_AGAIN_FILE]


def roll_again_text(site, roll_again) -> str:
    """``roll_again.geojson``: each area to roll again as one (Multi)Polygon, the
    union of its cells' squares, in WGS84 (RFC 7946), with its lot, size and
    what it lacks."""
    feats = []
    half = site.cell_m / 2
    for lot, ids, area in roll_again:
        ids = np.asarray(ids, np.int64)
        e = (ids % SITE_ROW + 0.5) * site.cell_m
        n = (ids // SITE_ROW + 0.5) * site.cell_m
        shape = shapely.union_all(shapely.box(e - half, n - half, e + half, n + half))

        def wgs84(xy):
            lat, lon = projection.to_wgs84(site.epsg, xy[:, 0], xy[:, 1])
            return np.round(np.column_stack([lon, lat]), GEOJSON_DECIMALS)

        geom = shapely.geometry.mapping(shapely.orient_polygons(shapely.transform(shape, wgs84)))
        feats.append({"type": "Feature", "geometry": geom,
                      "properties": {"lot": lot, **{k: _json_value(v) for k, v in area.items()
                                                    if k != "lacks"},
                                     "lacks": area["lacks"]}})
    doc = {"type": "FeatureCollection", "features": feats}
    return json.dumps(doc, separators=(",", ":"), allow_nan=False) + "\n"

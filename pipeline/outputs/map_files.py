"""The map files of a run: ``cells.parquet``, ``cells.geojson``, ``cells_ic.csv``.

Over every finished input with position, in input order:

- ``cells.parquet``: GeoParquet 1.1, one row per cell, its square polygon as
  WKB in the ``geometry`` column, in the UTM zone of the first mapped input;
  the CRS as PROJJSON in the file's ``geo`` metadata. Cells of an input in
  another zone are reprojected (their polygons are then not exactly square).
- ``cells.geojson``: the same cells as an RFC 7946 FeatureCollection in WGS84
  (longitude, latitude; exterior rings anticlockwise), coordinates to
  :data:`GEOJSON_DECIMALS` decimals (about 1 mm, far below any cell).
- ``cells_ic.csv``: one row per cell and pass, the intelligent-compaction
  data style (easting, northing, pass, k1, CMV, frequency, amplitude, GNSS
  quality), for Veta-like tools.

A run without any input with position writes none of them, and removes those
an earlier run left in the folder, so the folder never shows a stale map.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence

import lazy_loader as lazy
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .files import atomic_path, atomic_write_text
from .map_tables import CELL_COLUMNS, IC_COLUMNS

# loaded by the first map written: a log without position does without them
projection = lazy.load("pipeline.maps.projection", suppress_warning=True)
shapely = lazy.load("shapely")

MAP_FILES = ("cells.parquet", "cells.geojson", "cells_ic.csv")
GEOJSON_DECIMALS = 8
GEOPARQUET_VERSION = "1.1.0"


def _joined(parts: Sequence[dict], names: Sequence[str]) -> dict[str, list]:
    return {c: [v for p in parts for v in p[c]] for c in names}


def _corners(e: np.ndarray, n: np.ndarray, half: float) -> np.ndarray:
    """(cells, 5, 2) closed anticlockwise rings of squares around the centres."""
    de = np.array([-1, 1, 1, -1, -1]) * half
    dn = np.array([-1, -1, 1, 1, -1]) * half
    return np.stack([e[:, None] + de, n[:, None] + dn], axis=-1)


def _rings(maps: Sequence[dict], epsg_to: int | None) -> np.ndarray:
    """Every input's cell rings, in ``epsg_to`` (None: WGS84 lon/lat)."""
    out = []
    for m in maps:
        c = m["cells"]
        ring = _corners(np.asarray(c["easting_m"], float), np.asarray(c["northing_m"], float),
                        m["cell_m"] / 2)
        if epsg_to != m["epsg"]:
            lat, lon = projection.to_wgs84(m["epsg"], ring[..., 0], ring[..., 1])
            ring = (np.stack([lon, lat], axis=-1) if epsg_to is None
                    else np.stack(projection.to_projected(epsg_to, lat, lon), axis=-1))
        out.append(ring)
    return np.concatenate(out) if out else np.zeros((0, 5, 2))


def write_geoparquet(path: str, maps: Sequence[dict]) -> None:
    epsg = int(maps[0]["epsg"])
    rings = _rings(maps, epsg)
    geoms = shapely.polygons(rings)
    cells = _joined([m["cells"] for m in maps], CELL_COLUMNS)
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


def geojson_text(maps: Sequence[dict]) -> str:
    rings = np.round(_rings(maps, None), GEOJSON_DECIMALS)
    cells = _joined([m["cells"] for m in maps], CELL_COLUMNS)
    feats = []
    for i, ring in enumerate(rings):
        props = {k: _json_value(cells[k][i]) for k in CELL_COLUMNS}
        feats.append({"type": "Feature", "properties": props,
                      "geometry": {"type": "Polygon", "coordinates": [ring.tolist()]}})
    bbox = ([float(rings[..., 0].min()), float(rings[..., 1].min()),
             float(rings[..., 0].max()), float(rings[..., 1].max())] if feats else None)
    doc = {"type": "FeatureCollection", "bbox": bbox, "features": feats}
    return json.dumps(doc, separators=(",", ":"), allow_nan=False) + "\n"


def ic_csv_text(maps: Sequence[dict]) -> str:
    ic = _joined([m["ic"] for m in maps], IC_COLUMNS)
    lines = [",".join(IC_COLUMNS)]
    cols = [ic[c] for c in IC_COLUMNS]
    for row in zip(*cols, strict=True):
        lines.append(",".join("" if v is None else (repr(v) if isinstance(v, float) else str(v))
                              for v in row))
    return "\n".join(lines) + "\n"


def write_map_files(out_dir: str | os.PathLike, records: Sequence[dict]) -> list[str]:
    """Write the map files over the records with a map; returns their names."""
    maps = [r["map"] for r in records if r.get("map")]
    out_dir = os.fspath(out_dir)
    if not maps:
        for name in MAP_FILES:
            try:
                os.unlink(os.path.join(out_dir, name))
            except FileNotFoundError:
                pass
        return []
    write_geoparquet(os.path.join(out_dir, "cells.parquet"), maps)
    atomic_write_text(os.path.join(out_dir, "cells.geojson"), geojson_text(maps))
    atomic_write_text(os.path.join(out_dir, "cells_ic.csv"), ic_csv_text(maps))
    return list(MAP_FILES)

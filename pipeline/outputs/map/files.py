"""The map files of a site: ``cells.parquet``, ``cells.geojson``, ``cells_ic.csv``.

Over every input of the site with position (:mod:`pipeline.site.merge`), one
feature per cell of the site grid:

- ``cells.parquet``: GeoParquet 1.1, one row per cell, its square polygon as
  WKB in the ``geometry`` column, in the site's UTM zone; the CRS as PROJJSON
  in the file's ``geo`` metadata.
- ``cells.geojson``: the same cells as an RFC 7946 FeatureCollection in WGS84
  (longitude, latitude; exterior rings anticlockwise), coordinates to
  :data:`.geo.GEOJSON_DECIMALS` decimals (about 1 mm, far below any cell).
- ``cells_ic.csv``: one row per cell and pass (the cell-pass history, as IC
  servers keep it: machine, source, time, k1, modulus, CMV, frequency,
  amplitude, GNSS quality), for Veta-like tools.

A run without any input with position writes none of them, and removes those
an earlier run left in the folder, so the folder never shows a stale map.

The writing itself (:mod:`.geo`: shapely, pyproj, duckdb) loads through the
package only for a site with position.
"""

from __future__ import annotations

import contextlib
import os

from ... import outputs

MAP_FILES = ("cells.parquet", "cells.geojson", "cells_ic.csv")
#: With ``--lot FILE``: the areas to roll again, as a map layer.
ROLL_AGAIN_FILE = "roll_again.geojson"


def remove_map_files(out_dir: str | os.PathLike) -> None:
    """Remove the map files an earlier run left (a site without position)."""
    for name in MAP_FILES:
        try:
            os.unlink(os.path.join(os.fspath(out_dir), name))
        except FileNotFoundError:
            pass


def write_map_files(out_dir: str | os.PathLike, site, roll_again=()) -> list[str]:
    """Write the map files of the site (:class:`~pipeline.site.merge.SiteMap`, or
    None: the files are removed), and ``roll_again.geojson`` with ``--lot``
    (``roll_again``: ``(lot, cell ids, area)`` of each area); returns their names."""
    out_dir = os.fspath(out_dir)
    layer = os.path.join(out_dir, ROLL_AGAIN_FILE)
    if site is None or not roll_again:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(layer)
    if site is None:
        remove_map_files(out_dir)
        return []
    return outputs.map.geo.write_site_files(out_dir, site, roll_again)

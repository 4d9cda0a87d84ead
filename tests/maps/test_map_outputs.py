"""cells.parquet (GeoParquet), cells.geojson (RFC 7946) and cells_ic.csv of a mapped lot."""

from __future__ import annotations

import csv
import json

import numpy as np
import pyarrow.parquet as pq
import pytest
import shapely
from pyproj import CRS, Transformer

from pipeline.maps import build_lot_map
from pipeline.outputs.map.files import MAP_FILES, write_map_files
from pipeline.outputs.map.tables import cell_pass_table
from pipeline.site import merge, store

T0_NS = 1_780_300_800_000_000_000


@pytest.fixture(scope="module")
def written(lot_case, tmp_path_factory):
    c = lot_case
    lot_map, _ = build_lot_map(c.gnss, c.machine, c.windows, c.results, cell_m=0.5)
    out = tmp_path_factory.mktemp("map")
    machine = {"machine_id": "m", "drum_width_m": 2.1}
    store.write_part(out, store.part_path("cell_passes", "2026-06-01", "m", "ab" * 32),
                     cell_pass_table(lot_map, "lot.mcap", "ab" * 32, T0_NS, machine, {}))
    site = merge.site_map(out, lot_map.grid.epsg, lot_map.grid.cell_m)
    try:
        names = write_map_files(out, site)
    finally:
        site.close()
    assert names == list(MAP_FILES)
    return lot_map, out


def test_geoparquet_cells_are_the_grid_squares_in_utm(written):
    lot_map, out = written
    t = pq.read_table(out / "cells.parquet")
    geo = json.loads(t.schema.metadata[b"geo"])
    col = geo["columns"][geo["primary_column"]]
    assert geo["version"].startswith("1.") and col["encoding"] == "WKB"
    assert CRS.from_json_dict(col["crs"]) == CRS.from_epsg(32632)  # the lot's UTM zone
    polys = shapely.from_wkb(t.column("geometry").to_pylist())
    assert np.allclose(shapely.area(polys), 0.25, rtol=1e-9)
    cen = shapely.centroid(polys)
    assert np.allclose(shapely.get_x(cen), t.column("easting_m").to_numpy(), atol=1e-6)
    assert np.allclose(shapely.get_y(cen), t.column("northing_m").to_numpy(), atol=1e-6)
    minx, miny, maxx, maxy = shapely.total_bounds(polys)
    assert col["bbox"] == pytest.approx([minx, miny, maxx, maxy])
    # the site's cells in id order: the input's cells, by site id
    order = np.argsort(lot_map.grid.site_ids(lot_map.cell), kind="stable")
    assert t.column("pass_count").to_pylist() == lot_map.pass_count[order].tolist()


def test_geojson_is_wgs84_lon_lat_anticlockwise(written):
    lot_map, out = written
    doc = json.loads((out / "cells.geojson").read_text(),
                     parse_constant=lambda c: pytest.fail(f"{c} in GeoJSON"))
    assert doc["type"] == "FeatureCollection" and "crs" not in doc  # RFC 7946: WGS84 only
    feats = doc["features"]
    assert len(feats) == lot_map.cell.size
    to_utm = Transformer.from_crs(4326, 32632, always_xy=True)
    for f in feats[:: max(1, len(feats) // 200)]:
        ring = np.array(f["geometry"]["coordinates"][0])
        assert ring.shape == (5, 2) and np.array_equal(ring[0], ring[-1])
        assert 11 < ring[0, 0] < 12 and 48 < ring[0, 1] < 49  # longitude first
        x, y = ring[:-1, 0], ring[:-1, 1]
        assert np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0  # anticlockwise
        e, n = to_utm.transform(ring[:-1, 0], ring[:-1, 1])
        p = f["properties"]
        assert np.mean(e) == pytest.approx(p["easting_m"], abs=0.01)
        assert np.mean(n) == pytest.approx(p["northing_m"], abs=0.01)
        assert {"pass_count", "k1_last_n_per_m", "k1_last_low_n_per_m",
                "k1_last_high_n_per_m", "cmv_last"} <= set(p)


def test_ic_csv_has_a_row_per_cell_and_pass(written):
    lot_map, out = written
    with open(out / "cells_ic.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == int(lot_map.pass_count.sum())
    last = {}
    for r in rows:
        last[int(r["cell_id"])] = max(last.get(int(r["cell_id"]), 0), int(r["pass"]))
    ids = lot_map.grid.site_ids(lot_map.cell)
    assert [last[c] for c in ids.tolist()] == lot_map.pass_count[np.argsort(ids)].tolist() \
        or [last[c] for c in ids.tolist()] == lot_map.pass_count.tolist()
    assert {"easting_m", "northing_m", "pass", "k1_n_per_m", "cmv", "frequency_hz",
            "amplitude_mm", "gnss_quality"} <= set(rows[0])
    assert {r["gnss_quality"] for r in rows} <= {"4", "5", "0"}
    f = [float(r["frequency_hz"]) for r in rows if r["frequency_hz"]]
    assert np.allclose(f, 264.0 / (2 * np.pi))


def test_no_position_no_map_files_and_stale_ones_removed(tmp_path):
    (tmp_path / "cells.geojson").write_text("{}")
    assert write_map_files(tmp_path, None) == []
    assert not any((tmp_path / n).exists() for n in MAP_FILES)


def test_every_map_column_is_documented():
    from pipeline.outputs.map.columns import CELL_DOCS, IC_DOCS
    from pipeline.outputs.map.tables import CELL_COLUMNS, IC_COLUMNS

    assert [c.name for c in CELL_DOCS] == [*CELL_COLUMNS, "geometry"]
    assert [c.name for c in IC_DOCS] == list(IC_COLUMNS)

"""``analyze`` on the sample lot writes its map; a log without position writes none.

The sample lot (``data_samples/small_lot.mcap``: 3 lanes of 15 m, 3 passes
each, RTK fixes with a float and a lost episode) is checked against its
truth sidecar: pass counts and coverage, and the map's k1 against the drum's
k1 under the footprint.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
import shapely

from pipeline import chain
from pipeline.io.spot_tests import write_spot_tests
from pipeline.io.truth import read_truth
from pipeline.maps import SpotTests, build_lot_map

from .conftest import REPO, analyze

LOT = REPO / "data_samples" / "small_lot.mcap"
EDGE_M = 0.10


@pytest.fixture(scope="module")
def lot_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lot")
    truth = read_truth(LOT.with_name("small_lot.truth.json"))
    spots = truth["map"]["spot_tests"]
    spot_file = out.parent / "spots.csv"
    write_spot_tests(spot_file, SpotTests(np.array(spots["latitude_deg"]),
                                          np.array(spots["longitude_deg"]),
                                          np.array(spots["test_type"], dtype=object),
                                          np.array(spots["modulus_pa"])))
    proc = analyze(LOT, "--out", out, "--cell", "0.5", "--target-passes", "3",
                   "--target-k1", "2e7", "--spot-tests", spot_file)
    assert proc.returncode == 0, proc.stderr
    return out, truth


def _lot_cells(truth: dict, e: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inside the lot proper, and away from every footprint edge, from the truth's
    drum paths (each drive's path buffered by half the drum, flat ends)."""
    lot = truth["map"]["lot"]
    paths = [shapely.LineString(np.column_stack([d["easting_m"], d["northing_m"]]))
             for d in truth["map"]["drives"]]
    swept = [shapely.buffer(p, lot["drum_width_m"] / 2, cap_style="flat") for p in paths]
    pts = shapely.points(e, n)
    edge = np.min([shapely.distance(shapely.boundary(s), pts) for s in swept], axis=0)
    b = np.deg2rad(lot["bearing_deg"])
    de, dn = e - lot["origin_e_m"], n - lot["origin_n_m"]
    x, y = de * np.sin(b) + dn * np.cos(b), -de * np.cos(b) + dn * np.sin(b)
    width = (lot["drum_width_m"] - lot["overlap_m"]) * (lot["lanes"] - 1) + lot["drum_width_m"]
    inside = (x >= 0) & (x <= lot["lane_length_m"]) & (y >= 0) & (y <= width)
    return inside, edge > EDGE_M


def test_map_files_and_statistics_are_written(lot_run):
    out, _ = lot_run
    for name in ("cells.parquet", "cells.geojson", "cells_ic.csv"):
        assert (out / name).stat().st_size > 0
    entry = json.loads((out / "summary.json").read_text())["inputs"][0]
    stats = entry["map"]
    assert stats["crs"] == "EPSG:32632" and stats["cell_m"] == 0.5
    assert stats["target_passes"] == 3 and stats["target_k1_n_per_m"] == 2e7
    assert 0 < stats["area_at_target_passes_pct"] <= 100
    assert [c["coverage"] for c in stats["compaction_curve"]][:3] == [1, 2, 3]
    assert any("GNSS fix" in w and "masked" in w for w in entry["warnings"])
    html = (out / "report.html").read_text()
    assert "Map of the lot" in html and 'alt="map of the lot"' in html
    spots = stats["spot_tests"]
    print(f"\nsample lot spot tests: {spots['matched']} of {spots['tests']} on cells with k1, "
          f"R2 {spots['all']['r2']:.2f}")
    assert spots["matched"] == spots["tests"] == 16
    assert 'alt="spot tests against k1"' in html


def test_sample_map_against_its_truth(lot_run):
    out, truth = lot_run
    t = pq.read_table(out / "cells.parquet").to_pydict()
    cells = truth["map"]["cells"]
    key = {(round(e, 3), round(n, 3)): i for i, (e, n) in
           enumerate(zip(cells["easting_m"], cells["northing_m"], strict=True))}
    e, n = np.array(t["easting_m"]), np.array(t["northing_m"])
    idx = np.array([key.get((round(a, 3), round(b, 3)), -1) for a, b in zip(e, n, strict=True)])
    true_count = np.where(idx >= 0, np.asarray(cells["pass_count"])[np.maximum(idx, 0)], 0)
    inside, away = _lot_cells(truth, e, n)
    exact = np.array(t["pass_count"]) == true_count
    share = 100 * exact[inside & away].mean()
    print(f"\nsample lot: pass count exact in {share:.2f} % of {(inside & away).sum()} lot cells "
          f"away from footprint edges; {100 * exact[inside].mean():.2f} % of all lot cells")
    assert share >= 99.0
    # k1 of each cell's last pass with one against the drum's k1 there: the drive
    # is the analysis pass of that row of cells_ic.csv (one pass per drive)
    k1_true = np.asarray(cells["k1_per_pass_n_per_m"], dtype=float)
    with open(out / "cells_ic.csv", newline="") as fh:
        drive_of = {(int(r["cell_id"]), int(r["pass"])): int(r["analysis_pass"]) - 1
                    for r in csv.DictReader(fh)}
    last = np.array([np.nan if v is None else v for v in t["k1_last_n_per_m"]])
    got = []
    for i, (j, c) in enumerate(zip(idx, t["k1_last_pass"], strict=True)):
        if j < 0 or c < 1 or not np.isfinite(last[i]) or not inside[i]:
            continue
        drive = drive_of[(t["cell_id"][i], c)]
        if drive >= 0 and np.isfinite(k1_true[drive, j]):
            got.append(last[i] / k1_true[drive, j] - 1)
    rms = float(np.sqrt(np.mean(np.square(got))))
    sources = set(t["k1_last_source"]) - {""}
    print(f"sample lot: last k1 RMS {100 * rms:.1f} % over {len(got)} lot cells "
          f"(k1 source: {', '.join(sorted(sources))})")
    assert len(got) > 0.5 * inside.sum()
    if sources == {"pass"}:
        # no stiffness track: one k1 per pass, its mean, against soil that varies by
        # 12-28 % (CV) along each pass of this lot; the goal needs the track
        assert 0.05 < rms < 0.5
    else:
        assert rms <= 0.05


def test_mapping_time_is_printed_beside_the_run():
    # the map's share of the run is a benchmark goal (``make bench`` measures it
    # on an hour-long lot, RESULTS.md): printed here, not asserted, since a test
    # must not hang on wall-clock time; the map itself must be there
    t0 = time.perf_counter()
    fr = chain.analyze_file(str(LOT))
    run_s = time.perf_counter() - t0
    from pipeline import io

    rec = io.read(str(LOT))
    t1 = time.perf_counter()
    build_lot_map(rec.gnss, rec.machine, [p.window for p in fr.passes],
                  [p.result for p in fr.passes])
    map_s = time.perf_counter() - t1
    print(f"\nmapping {map_s:.2f} s of a {run_s:.1f} s analysis of a {fr.duration_s:.0f} s log "
          f"({100 * map_s / run_s:.1f} %, goal <= 10 %)")
    assert fr.lot_map is not None
    assert fr.lot_map.cell.size > 0 and np.all(fr.lot_map.pass_count >= 1)


def test_log_without_position_has_no_map(tmp_path):
    proc = analyze(REPO / "data_samples" / "low_speed.mcap", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert not any((tmp_path / n).exists() for n in ("cells.parquet", "cells.geojson",
                                                     "cells_ic.csv"))
    entry = json.loads((tmp_path / "summary.json").read_text())["inputs"][0]
    assert "map" not in entry


def test_log_without_position_does_not_load_the_map_stage(tmp_path):
    """Start-up and run time of logs without position: no pyproj, shapely, duckdb or map
    module (a ``lazy_loader`` proxy named for one, not yet run, is not an import;
    nor is the ``pipeline.maps`` package, whose names load on first use)."""
    code = ("import sys; from pipeline.cli import main; "
            f"rc = main(['analyze', {str(REPO / 'data_samples' / 'low_speed.mcap')!r}, "
            f"'--out', {str(tmp_path)!r}, '--quiet']); "
            "print(sorted(m for m in sys.modules if (m in ('pyproj', 'shapely', 'duckdb') "
            "or m.startswith(('pipeline.maps.', 'pipeline.site.merge', "
            "'pipeline.site.lots'))) "
            "and type(sys.modules[m]).__name__ != '_LazyModule')); "
            "sys.exit(rc)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"

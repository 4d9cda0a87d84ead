"""A site over two days and two machines: ``analyze DAY1 --out DIR``, then
``analyze DAY2 --out DIR --resume``, against the simulator's truth and against
one run over both days.

The lot (3 lanes of 15 m for the 2.1 m drum of the paper's machine on day 1,
4 lanes for the 1.7 m drum of a heavier roller on day 2) lies on one soil
whose Young's modulus field compacts with every vibrating pass of either
machine; each machine's ``k1`` comes from the simulator's own contact law
(:mod:`pipeline.simulate.lot_contact`), not the pipeline's formula.
"""

from __future__ import annotations

import csv
import dataclasses
import json

import numpy as np
import pyarrow.parquet as pq
import pytest
import shapely

from pipeline.io.mcap.writer import write_mcap
from pipeline.maps.projection import to_wgs84
from pipeline.simulate.lot import LotSpec, lot_outline, to_lot
from pipeline.simulate.lot_run import lot_machine
from pipeline.simulate.lot_site import SiteRun, simulate_site
from pipeline.simulate.lot_soil import SoilSpec
from pipeline.simulate.samples import EPOCH_NS, HOUR_NS, heavy_roller, paper_damped
from pipeline.simulate.sensors import SensorSpec

from .conftest import analyze

EDGE_M = 0.10
SPEC = LotSpec(lanes=3, lane_length_m=15.0, passes_per_lane=3, approach_m=9.0,
               lane_change_m=4.0, speed_range_m_s=(3.0 / 3.6, 6.0 / 3.6), float_episodes=1,
               float_s=4.0, lost_episodes=1, lost_s=2.5)
SPEC_B = dataclasses.replace(SPEC, lanes=4, passes_per_lane=2, drum_width_m=1.7,
                             antenna_forward_m=1.8, antenna_left_m=-0.3)
#: The soil's Young's modulus at its plateau (Pa), compacting fast toward it.
SOIL = SoilSpec(k1_plateau_n_per_m=4.0e7, first_ratio=0.6, rate=0.25)


def _runs() -> list[SiteRun]:
    a = lot_machine(paper_damped(), SPEC)
    b = dataclasses.replace(lot_machine(heavy_roller(), SPEC_B, drum_radius_m=0.6),
                            machine_id="heavy-roller-sim")
    return [SiteRun(a, SPEC, EPOCH_NS + 12 * HOUR_NS, "day1_roller_a.mcap"),
            SiteRun(b, SPEC_B, EPOCH_NS + 36 * HOUR_NS, "day2_roller_b.mcap",
                    omega_op_rad_s=2 * np.pi * 30.0)]


def _lot_file(path, spec: LotSpec) -> None:
    e, n = lot_outline(spec).T
    lat, lon = to_wgs84(spec.epsg, e, n)
    ring = np.column_stack([lon, lat]).tolist()
    doc = {"type": "FeatureCollection", "features": [{
        "type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring + ring[:1]]},
        "properties": {"name": "lot A", "target_passes": 4, "target_modulus_mn_per_m2": 45.0,
                       "poisson_ratio": 0.3}}]}
    path.write_text(json.dumps(doc))


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    logs = tmp_path_factory.mktemp("site_logs")
    recs, truths, _ = simulate_site(_runs(), SOIL, SensorSpec(accel_rate_hz=500.0), seed=2626)
    paths = []
    for rec, t in zip(recs, truths, strict=True):
        p = logs / t.run.source
        write_mcap(p, rec, encoding="protobuf", compression="zstd")
        paths.append(p)
    lot = logs / "lot.geojson"
    _lot_file(lot, SPEC)
    out = tmp_path_factory.mktemp("site_out")
    day1 = analyze(paths[0], "--out", out, "--lot", lot, "--quiet")
    assert day1.returncode == 0, day1.stderr
    day2 = analyze(paths[1], paths[0], "--out", out, "--resume", "--lot", lot, "--quiet")
    assert day2.returncode == 0, day2.stderr
    one = tmp_path_factory.mktemp("site_one")
    both = analyze(paths[0], paths[1], "--out", one, "--lot", lot, "--quiet")
    assert both.returncode == 0, both.stderr
    return out, one, truths


def _cells(out):
    return pq.read_table(out / "cells.parquet").to_pydict()


def _ic(out) -> dict:
    with open(out / "cells_ic.csv", newline="") as fh:
        return {(int(r["cell_id"]), int(r["pass"])): r for r in csv.DictReader(fh)}


def _inside_lanes(truths, e, n) -> np.ndarray:
    """Cells inside the lot proper and away from every drive's footprint edge."""
    pts = shapely.points(e, n)
    edge = np.full(e.size, np.inf)
    for t in truths:
        for poly in t.lot.polygons:
            edge = np.minimum(edge, shapely.distance(shapely.boundary(poly), pts))
    x, y = to_lot(SPEC, e, n)
    width = (SPEC.drum_width_m - SPEC.overlap_m) * (SPEC.lanes - 1) + SPEC.drum_width_m
    return (x >= 0) & (x <= SPEC.lane_length_m) & (y >= 0) & (y <= width) & (edge > EDGE_M)


def test_second_day_does_not_analyse_the_first_again(site):
    out, _, _ = site
    doc = json.loads((out / "summary.json").read_text())
    run = doc["site"]["run"]
    assert run["analysed"] == ["day2_roller_b.mcap"] and run["resumed"] == ["day1_roller_a.mcap"]
    assert [e["source"] for e in doc["inputs"]] == ["day1_roller_a.mcap", "day2_roller_b.mcap"]
    assert sorted(doc["site"]["map"]["machines"]) == ["bratu-case-study-damped",
                                                      "heavy-roller-sim"]
    days = sorted(p.name for p in (out / "site" / "cell_passes").iterdir())
    assert days == ["day=2026-06-01", "day=2026-06-02"]


def test_resumed_site_equals_one_run_over_both_days(site):
    out, one, _ = site
    for name in ("passes.csv", "cells_ic.csv", "cells.geojson"):
        assert (out / name).read_bytes() == (one / name).read_bytes(), name
    a = json.loads((out / "summary.json").read_text())["site"]
    b = json.loads((one / "summary.json").read_text())["site"]
    assert a["map"] == b["map"] and a["lots"] == b["lots"]


def test_pass_count_and_last_k1_against_the_truth(site):
    out, _, truths = site
    c = _cells(out)
    e, n = np.array(c["easting_m"]), np.array(c["northing_m"])
    per_run = [t.truth_cells(e, n) for t in truths]
    true_count = sum(t["pass_count"] for t in per_run)
    inside = _inside_lanes(truths, e, n)
    exact = np.array(c["pass_count"]) == true_count
    share = 100 * exact[inside].mean()
    print(f"\nsite: pass count exact in {share:.2f} % of {inside.sum()} cells inside the lanes")
    assert share >= 99.0
    ic = _ic(out)
    run_of = {t.run.source: k for k, t in enumerate(truths)}
    err = []
    for i, (cid, p) in enumerate(zip(c["cell_id"], c["k1_last_pass"], strict=True)):
        k1 = c["k1_last_n_per_m"][i]
        if not inside[i] or p < 1 or k1 is None:
            continue
        row = ic[(cid, p)]
        truth = per_run[run_of[row["source"]]]["k1_per_drive"][int(row["analysis_pass"]) - 1, i]
        if np.isfinite(truth):
            err.append(k1 / truth - 1)
    rms = float(np.sqrt(np.mean(np.square(err))))
    print(f"site: last k1 RMS {100 * rms:.2f} % over {len(err)} cells")
    assert len(err) > 0.5 * inside.sum() and rms <= 0.05


def test_the_two_machines_agree_on_the_modulus(site):
    out, _, truths = site
    last: dict[tuple[int, str], tuple[float, float, float]] = {}
    settled = set()  # cells whose day-1 value is from their 3rd pass or later
    for (cid, p), r in sorted(_ic(out).items()):
        if r["modulus_mn_per_m2"]:
            last[(cid, r["machine_id"])] = tuple(float(r[k]) for k in (
                "modulus_mn_per_m2", "modulus_low_mn_per_m2", "modulus_high_mn_per_m2"))
            if r["machine_id"] == "bratu-case-study-damped":
                (settled.add if p >= 3 else settled.discard)(cid)
    a_id, b_id = "bratu-case-study-damped", "heavy-roller-sim"
    # the same soil: compacted to within 2.5 % of its plateau before machine A's
    # last pass (its 1st and 2nd passes see 60 % and 90 % of it)
    shared = sorted({c for c, m in last if m == a_id} & {c for c, m in last if m == b_id}
                    & settled)
    d, tol = [], []
    for cid in shared:
        (ea, la, ha), (eb, lb, hb) = last[(cid, a_id)], last[(cid, b_id)]
        sa, sb = np.log(ha / la) / (2 * 1.96), np.log(hb / lb) / (2 * 1.96)
        d.append(abs(np.log(ea / eb)))
        tol.append(1.96 * np.hypot(sa, sb))
    d, tol = np.array(d), np.array(tol)
    share = 100 * float((d <= tol).mean())
    print(f"\nsite: modulus of the two machines agrees in {share:.1f} % of {d.size} shared "
          f"cells; |d ln E| median {np.median(d):.3f}, p95 {np.percentile(d, 95):.3f} "
          f"(tolerance median {np.median(tol):.3f})")
    assert d.size > 100 and share >= 95.0
    assert np.median(d) <= 0.08  # sharper than the intervals, which share the formula's terms


def test_lot_statistics_and_roll_again(site):
    out, _, _ = site
    lots = json.loads((out / "summary.json").read_text())["site"]["lots"]
    (lot,) = lots
    assert lot["name"] == "lot A" and lot["targets"]["passes"] == 4
    assert lot["polygon_area_m2"] == pytest.approx(15.0 * 6.1, rel=1e-3)
    assert 95 <= lot["rolled_area_pct"] <= 100
    curve = lot["compaction_curve"]
    assert [c["coverage"] for c in curve][:4] == [1, 2, 3, 4]
    assert curve[1]["gain_pct"] > 0
    areas = lot["roll_again"]
    assert lot["roll_again_areas"] >= len(areas) > 0
    assert all(a["lacks"] for a in areas) and areas[0]["area_m2"] >= areas[-1]["area_m2"]
    layer = json.loads((out / "roll_again.geojson").read_text())
    assert len(layer["features"]) == len(areas)
    shape = shapely.geometry.shape(layer["features"][0]["geometry"])
    assert shape.is_valid and shape.geom_type in ("Polygon", "MultiPolygon")
    print(f"\nsite lot: {lot['area_at_target_passes_pct']:.1f} % at 4 passes, "
          f"{lot['area_at_target_modulus_pct']:.1f} % at 45 MN/m2, "
          f"{lot['roll_again_areas']} areas to roll again, the largest "
          f"{areas[0]['area_m2']:.1f} m2")


def test_the_sql_of_docs_site_md_runs_on_the_store(site):
    import os
    import re

    import duckdb

    from .conftest import REPO

    out, _, _ = site
    blocks = re.findall(r"```sql\n(.*?)```", (REPO / "docs" / "site.md").read_text(), re.S)
    assert len(blocks) == 3
    cwd = os.getcwd()
    os.chdir(out)  # the walk-through runs from the output folder
    try:
        results = [duckdb.sql(sql).fetchall() for sql in blocks]
    finally:
        os.chdir(cwd)
    per_cell, below, by_day = results
    cells = pq.read_table(out / "cells.parquet").to_pydict()
    assert sorted(r[3] for r in per_cell) == sorted(cells["pass_count"])
    assert 0 < len(below) < len(per_cell)
    assert [str(r[0]) for r in by_day] == ["2026-06-01", "2026-06-02"]

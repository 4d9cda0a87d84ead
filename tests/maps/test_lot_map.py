"""The map of a simulated lot against its truth (6 lanes x 50 m, 2.1 m drum, 24 drives).

Prints the figures of the goals: k1 per cell against the truth, exact pass
counts, coverage, and the drum's position on reverse passes.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.maps import build_lot_map
from pipeline.simulate.lot import drum_pose, lot_outline, to_lot, to_projected
from pipeline.simulate.lot_soil import edge_distance

from .conftest import windows_and_results

#: Cells whose centre lies this close to a footprint edge are "footprint edges aside" (m).
EDGE_M = 0.10


@pytest.fixture(scope="module")
def mapped(lot_case):
    c = lot_case
    lot_map, notes = build_lot_map(c.gnss, c.machine, c.windows, c.results, cell_m=0.5,
                                   target_passes=4, boundary_en=lot_outline(c.lot.spec))
    assert lot_map is not None, notes
    truth = c.lot.truth_cells(lot_map.easting_m, lot_map.northing_m)
    return lot_map, notes, truth


def in_lot(spec, e, n):
    """Inside the lot proper (the lanes from x = 0 to the lane length), not the
    approaches where the roller changes lanes."""
    x, y = to_lot(spec, e, n)
    width = (spec.drum_width_m - spec.overlap_m) * (spec.lanes - 1) + spec.drum_width_m
    return (x >= 0) & (x <= spec.lane_length_m) & (y >= 0) & (y <= width)


def test_pass_count_exact_away_from_footprint_edges(lot_case, mapped):
    lot_map, _, truth = mapped
    e, n = lot_map.easting_m, lot_map.northing_m
    lot = in_lot(lot_case.lot.spec, e, n)
    away = (edge_distance(lot_case.lot.polygons, e, n) > EDGE_M) & lot
    exact = lot_map.pass_count == truth["pass_count"]
    share = 100 * exact[away].mean()
    print(f"\npass count exact in {share:.2f} % of {away.sum()} lot cells away from footprint "
          f"edges (goal >= 99 %); {100 * exact[lot].mean():.2f} % of all {lot.sum()} lot "
          f"cells; {100 * exact[~lot].mean():.1f} % of {(~lot).sum()} cells in the approaches "
          "(lane changes)")
    assert share >= 99.0


def test_k1_per_cell_against_truth(mapped):
    lot_map, _, truth = mapped
    cp = lot_map.passes
    # every (cell, pass) the map has a k1 for, against the drum's k1 when it passed the cell
    pos = np.searchsorted(lot_map.cell, cp.cell)
    true = truth["k1_per_drive"][cp.drive, pos]
    both = np.isfinite(cp.k1_n_per_m) & np.isfinite(true)
    rel = cp.k1_n_per_m[both] / true[both] - 1
    last = lot_map.last_value("k1_n_per_m")
    true_last = np.array([truth["k1_per_drive"][cp.drive[j], i] if j >= 0 else np.nan
                          for i, j in enumerate(lot_map.last_k1)])
    ok = np.isfinite(last) & np.isfinite(true_last)
    rms_last = float(np.sqrt(np.mean((last[ok] / true_last[ok] - 1) ** 2)))
    rms = float(np.sqrt(np.mean(rel ** 2)))
    print(f"\nk1 per cell and pass: RMS {100 * rms:.2f} % over {both.sum()} values; last k1: "
          f"RMS {100 * rms_last:.2f} % over {ok.sum()} cells (goal <= 5 %); "
          f"{100 * np.isfinite(last).mean():.1f} % of mapped cells have a k1")
    assert both.sum() > 0.5 * cp.cell.size
    assert rms <= 0.05 and rms_last <= 0.05


def test_per_pass_fallback_is_the_pass_mean(lot_case):
    """Without a track the cells carry the pass's single k1: reported, not hidden."""
    c = lot_case
    windows, results = windows_and_results(c.lot, np.random.default_rng(1), with_track=False)
    lot_map, notes = build_lot_map(c.gnss, c.machine, windows, results, cell_m=0.5)
    assert any("no stiffness track" in n for n, _ in notes)
    truth = c.lot.truth_cells(lot_map.easting_m, lot_map.northing_m)
    cp = lot_map.passes
    true = truth["k1_per_drive"][cp.drive, np.searchsorted(lot_map.cell, cp.cell)]
    both = np.isfinite(cp.k1_n_per_m) & np.isfinite(true)
    rms = float(np.sqrt(np.mean((cp.k1_n_per_m[both] / true[both] - 1) ** 2)))
    print(f"\nper-pass fallback (no track): k1 per cell and pass RMS {100 * rms:.1f} % "
          "(the soil's variation along each pass)")
    assert set(cp.k1_source[both]) == {"pass"}
    assert rms > 0.05  # the field varies along a pass: one value per pass cannot map it


def test_coverage_within_half_a_point(lot_case, mapped):
    lot_map, _, _ = mapped
    # the truth's coverage on the truth grid itself (the lot's cells any drive covers)
    e, n = lot_map.grid.centres(np.arange(lot_map.grid.nx * lot_map.grid.ny))
    count = lot_case.lot.truth_cells(e, n)["pass_count"]
    covered = (count > 0) & in_lot(lot_case.lot.spec, e, n)
    count = count[covered]
    covered = count > 0
    # up to the lanes' own pass count; beyond it only the 10 cm overlap strips
    # count, a footprint-edge effect (printed, not a goal)
    planned = lot_case.lot.spec.passes_per_lane
    for p in range(1, planned + 3):
        true_pct = 100 * (count[covered] >= p).mean()
        got = lot_map.stats["area_pct_by_min_passes"].get(str(p), 0.0)
        goal = "goal within 0.5" if p <= planned else "overlap strips only: footprint edges"
        print(f"\narea with >= {p} passes: map {got:.2f} %, truth {true_pct:.2f} % "
              f"(difference {got - true_pct:+.2f} points, {goal})", end="")
        if p <= planned:
            assert abs(got - true_pct) <= 0.5
    assert lot_map.stats["area_at_target_passes_pct"] == lot_map.stats[
        "area_pct_by_min_passes"]["4"]
    area_true = covered.sum() * 0.25
    print(f"\nmapped area {lot_map.stats['area_m2']:.1f} m2, truth {area_true:.1f} m2")


def test_reverse_passes_put_the_drum_where_it_is(lot_case, mapped):
    lot_map, notes, _ = mapped
    tr = lot_map.track
    spec = lot_case.lot.spec
    assert spec.antenna_forward_m > 1 and lot_case.lot.drives[1].sense < 0
    x, y, fx, fy = drum_pose(spec, lot_case.lot.drives, tr.t_s)
    e, n = to_projected(spec, x, y)
    err = np.hypot(tr.drum_e_m - e, tr.drum_n_m - n)
    lot = in_lot(spec, e, n)
    rev = (tr.sense < 0) & lot
    fwd = (tr.sense > 0) & lot
    # the naive drum (facing = direction of travel) on the reverse passes
    naive_e = tr.antenna_e_m + spec.antenna_forward_m * (tr.facing_e * tr.sense) \
        - spec.antenna_left_m * (tr.facing_n * tr.sense)
    naive = np.abs(naive_e - e)[rev]
    print(f"\ndrum centre error in the lot: reverse passes median {100 * np.median(err[rev]):.1f} cm, "
          f"p99 {100 * np.quantile(err[rev], 0.99):.1f} cm; forward median "
          f"{100 * np.median(err[fwd]):.1f} cm; facing taken as travel direction: median "
          f"{np.median(naive):.2f} m off in easting alone")
    assert rev.sum() > 1000 and fwd.sum() > 1000
    assert np.quantile(err[rev], 0.99) < 0.15 and np.quantile(err[fwd], 0.99) < 0.15
    assert np.median(naive) > 1.0
    assert any("taken as forward" in n for n, _ in notes)
    assert int(tr.drive.max()) + 1 == len(lot_case.lot.drives)

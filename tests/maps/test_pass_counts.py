"""Passes per cell on the sample lot: vibrating passes only, lane ends not inflated.

``data_samples/small_lot.mcap`` is three lanes of 15 m rolled three times each.
Every drive also crosses the strips at the lane ends with the vibration off
(the lane changes, the approach before the vibrator starts): those drives
compact nothing and are no passes over a cell.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from pipeline.io.truth import read_truth

LOT = Path(__file__).resolve().parents[2] / "data_samples" / "small_lot.mcap"
#: Cells this close to a lane's side (m) are in the overlap strip of two lanes
#: or at the footprint's edge, where the centre of a cell may lie under either.
SIDE_M = 0.3


@pytest.fixture(scope="module")
def lot(small_lot_result):
    fr = small_lot_result
    spec = read_truth(LOT.with_name("small_lot.truth.json"))["map"]["lot"]
    m = fr.lot_map
    b = np.deg2rad(spec["bearing_deg"])
    de, dn = m.easting_m - spec["origin_e_m"], m.northing_m - spec["origin_n_m"]
    x, y = de * np.sin(b) + dn * np.cos(b), -de * np.cos(b) + dn * np.sin(b)
    return m, spec, x, y


def _lane_centres(spec) -> np.ndarray:
    w = spec["drum_width_m"]
    return w / 2 + np.arange(spec["lanes"]) * (w - spec["overlap_m"])


def test_the_cells_inside_each_lane_read_its_three_passes(lot):
    m, spec, x, y = lot
    along = (x >= 0) & (x <= spec["lane_length_m"])
    for i, yc in enumerate(_lane_centres(spec), start=1):
        inside = along & (np.abs(y - yc) <= spec["drum_width_m"] / 2 - SIDE_M)
        assert inside.sum() > 50, i
        assert Counter(m.pass_count[inside].tolist()) == {3: int(inside.sum())}, f"lane {i}"


def test_drives_with_the_vibrator_off_are_no_passes(lot):
    m = lot[0]
    cp = m.passes
    assert cp.cell.size and np.all(cp.pass_no > 0)
    assert set(cp.mode.tolist()) == {"vibratory"}
    # each cell's count is its number of cell passes, all of them vibrating
    assert int(m.pass_count.sum()) == cp.cell.size


def test_the_lane_ends_are_not_counted_by_every_drive(lot):
    m, spec, x, y = lot
    sides = np.concatenate([_lane_centres(spec) - spec["drum_width_m"] / 2 + spec["overlap_m"],
                            _lane_centres(spec) + spec["drum_width_m"] / 2])
    off_side = np.min(np.abs(y[:, None] - sides[None, :]), axis=1) > SIDE_M
    ends = ((x < 0) | (x > spec["lane_length_m"])) & off_side
    counts = m.pass_count[ends]
    print(f"\nlane ends: {ends.sum()} cells, passes per cell {dict(Counter(counts.tolist()))}")
    # a lane end holds its lane's three passes; the few 4 are the drum track's
    # lever arm on a lane change's S-curve with the vibrator already running
    assert np.mean(counts <= 3) >= 0.97
    assert counts.max() <= 4

"""The report's map section draws the lot's compaction curve lane by lane:
three lanes rolled three times each are three rising curves of three passes,
never one line of nine whose lane changes read as softening."""

from __future__ import annotations

from pipeline.outputs.lanes import pass_lanes
from pipeline.outputs.report.map import map_section
from pipeline.outputs.report.map_curve import curve_plot, lane_curves


def test_the_curve_groups_the_passes_by_lane(small_lot_result):
    fr = small_lot_result
    points = lane_curves(fr.lot_map, pass_lanes(fr), [p.result.pass_no for p in fr.passes])
    by_lane: dict = {}
    for p in points:
        by_lane.setdefault(p.lane, []).append(p)
    assert {lane: [p.pass_no for p in pts] for lane, pts in by_lane.items()} == {
        1: [1, 2, 3], 2: [4, 5, 6], 3: [7, 8, 9]}
    for pts in by_lane.values():
        assert [p.x for p in pts] == [1, 2, 3]
        k1 = [p.k1_mean_n_per_m for p in pts]
        assert k1 == sorted(k1)  # each lane compacts; no drop at a lane change
        assert all(p.gain_pct > 0 for p in pts[1:])
    fig = curve_plot(points)
    (ax,) = fig.axes
    # one line per lane, each over its own passes 1 to 3
    assert [list(c.lines[0].get_xdata()) for c in ax.containers] == [[1, 2, 3]] * 3
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "lane 1: passes 1, 2, 3", "lane 2: passes 4, 5, 6", "lane 3: passes 7, 8, 9"]


def test_without_lanes_the_curve_is_by_each_cells_pass(small_lot_result):
    points = lane_curves(small_lot_result.lot_map, None, [])
    assert {p.lane for p in points} == {None}
    assert [p.x for p in points][:3] == [1, 2, 3]


def test_the_map_section_shows_the_lane_curve(small_lot_result):
    html = "\n".join(map_section(small_lot_result))
    assert 'alt="the lot\'s compaction curve, lane by lane"' in html
    assert "per lane, each of its passes counted over the lane" in html

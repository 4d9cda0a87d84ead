"""The map's key: a rolled cell without k1 is not white like ground not rolled,
and the key says what the cells' values stand on (report and recording)."""

from __future__ import annotations

import numpy as np
import rerun as rr
from matplotlib.collections import PatchCollection

from pipeline.outputs.map.cells import NO_K1_HATCH, NO_K1_RGB, from_lot_map, legend_entries
from pipeline.outputs.report.map import map_plot, map_section
from pipeline.outputs.rerun import log as rerun_log
from tests.outputs.rerun.test_rerun_log import read_entity


def test_the_key_names_rolled_without_k1_apart_from_not_rolled(small_lot_result):
    cells = from_lot_map(small_lot_result.lot_map)
    none = int((~cells.has_k1).sum())
    assert 0 < none < cells.col.size  # the run-ups and run-downs carry no k1
    key = legend_entries(cells)
    assert key[0].startswith("coloured: k1 of each cell's latest pass with a k1: read from "
                             "that pass's stiffness track")
    assert key[1].startswith(f"grey, hatched: rolled, no k1 ({none} cells")
    assert key[2] == "white: not rolled"
    fig = map_plot(cells)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == key[:3]
    hatched = [c for c in fig.axes[0].collections if isinstance(c, PatchCollection)]
    assert len(hatched) == 1 and hatched[0].get_hatch() == NO_K1_HATCH
    assert len(hatched[0].get_paths()) == none
    html = "\n".join(map_section(small_lot_result))
    assert "Grey, hatched: rolled, no k1" in html and "White: not rolled" in html


def test_the_recording_map_has_the_same_key(small_lot_result, tmp_path):
    rr.set_strict_mode(True)
    path = tmp_path / "small_lot.rrd"
    rerun_log.write_rrd(path, small_lot_result)
    cells = from_lot_map(small_lot_result.lot_map)
    (labels,) = read_entity(path, "/map/top/legend", static=True)["Points2D:labels"]
    assert labels[-1] == "rolled, no k1" and labels[0].startswith("k1 ")
    (colors,) = read_entity(path, "/map/geo/last", static=True)["GeoPoints:colors"]
    rgba = np.array(colors, dtype=np.uint32)
    grey = (NO_K1_RGB[0] << 24) | (NO_K1_RGB[1] << 16) | (NO_K1_RGB[2] << 8) | 255
    # one point per rolled cell; the grey ones are the cells without k1
    assert rgba.size == cells.col.size
    assert int((rgba == grey).sum()) == int((~cells.has_k1).sum())
    ((doc,),) = read_entity(path, "/map/caption", static=True)["TextDocument:text"]
    assert "- grey: rolled, no k1" in doc and "- no disc: not rolled" in doc
    assert "stiffness track" in doc


def test_a_recording_with_a_map_opens_on_its_one_timeline(small_lot_result, tmp_path):
    """The map's passes are logged at their times: without care Rerun adds its
    wall-clock ``log_time`` to them, and the viewer opened small_lot on it (every
    plot of the Overview empty, its axis spanning centuries)."""
    rr.set_strict_mode(True)
    path = tmp_path / "small_lot.rrd"
    rerun_log.write_rrd(path, small_lot_result)
    reader = rr.chunk.RrdReader(str(path))
    columns = set()
    for c in reader.stream().to_chunks():
        columns.update(c.to_record_batch().schema.names)
    assert rerun_log.TIMELINE in columns
    assert not {"log_time", "log_tick"} & columns
    chosen = [v for store in reader.blueprints()
              for c in reader.stream(store=store).to_chunks()
              for k, v in c.to_record_batch().to_pydict().items()
              if k == "TimePanelBlueprint:timeline"]
    assert chosen == [[[rerun_log.TIMELINE]]], chosen

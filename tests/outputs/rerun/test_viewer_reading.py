"""The recording as it opens: labels that do not run into each other, the
spectrograms' colour scale, the passes table in the report's units."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from pipeline.outputs.rerun import log as rerun_log
from pipeline.outputs.rerun.layout import SHOWN_PASS_COLUMNS, blueprint, compaction_plot
from tests.outputs.rerun.test_rerun_log import read_entity
from tests.outputs.test_site_reading import _lot


@pytest.fixture(scope="module")
def rrd(tmp_path_factory, file_result):
    rr.set_strict_mode(True)
    p = tmp_path_factory.mktemp("viewer") / "synthetic.rrd"
    rerun_log.write_rrd(p, file_result)
    return p


def test_the_compaction_plot_names_passes_by_number_and_each_lane_once(file_result):
    fr = _lot(file_result, [12e6, 19e6, 22e6, 12.5e6, 19.5e6, 22.5e6])
    parts = dict(compaction_plot(fr))
    labels = [str(x) for x in parts["ticks"].labels.as_arrow_array().to_pylist()]
    assert labels[:6] == ["1", "2", "3", "4", "5", "6"]  # short: side by side, no overlap
    lanes = [str(x) for x in parts["lanes"].labels.as_arrow_array().to_pylist()]
    assert lanes == ["lane 1", "lane 2"]
    x = parts["lanes"].positions.as_arrow_array().to_pylist()
    assert x[0][0] < x[1][0]  # under their groups, in order


def test_spectrograms_carry_a_db_colour_scale_and_dark_labels(rrd, file_result):
    (sp,) = [s for s in file_result.spectrograms if s.channel == "drum_accel"]
    base = f"/spectrogram/{sp.channel}"
    (labels,) = read_entity(rrd, f"{base}/colour_scale/labels", static=True)["Points2D:labels"]
    assert labels[0] == "0 dB = strongest" and labels[-1] == "-80 dB"
    (img,) = read_entity(rrd, f"{base}/image", static=True)["Image:format"]
    (bar,) = read_entity(rrd, f"{base}/colour_scale/image", static=True)["Image:format"]
    assert bar[0]["height"] == img[0]["height"]  # the scale spans the image
    (shift,) = read_entity(rrd, f"{base}/colour_scale", static=True)[
        "Transform3D:translation"]
    assert shift[0][0] > img[0]["width"]  # right of the image, not over it
    for entity in ("axes", "pass_names"):
        (colors,) = read_entity(rrd, f"{base}/{entity}", static=True)["Points2D:colors"]
        rgb = [((c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255) for c in colors]
        assert all(max(v) <= 180 for v in rgb), (entity, rgb)  # readable on the label box


def test_the_passes_table_shows_the_reports_units(rrd, file_result):
    d = read_entity(rrd, "/passes")
    order = np.argsort([v.total_seconds() for v in d[rerun_log.TIMELINE]])
    col = {k.split(":")[-1]: [d[k][i][0] for i in order] for k in d if k != rerun_log.TIMELINE}
    row = file_result.passes[0].result.row
    assert col["k1_mn_per_m"][0] == pytest.approx(row["k1_n_per_m"] / 1e6, abs=0.006)
    assert col["f_op_hz"][0] == pytest.approx(row["omega_op_rad_s"] / (2 * np.pi), abs=0.06)
    assert np.isnan(col["k1_mn_per_m"][1])  # not identifiable: no k1
    bp = blueprint(file_result)
    compaction = next(t for t in bp.root_container.contents if t.name == "Compaction")
    (table,) = [v for v in compaction.contents if type(v).__name__ == "DataframeView"]
    (shown,) = table.properties["DataframeQuery"].select.as_arrow_array().to_pylist()
    assert shown["time_columns"] == [rerun_log.TIMELINE]
    assert [c["component"] for c in shown["component_columns"]] == list(SHOWN_PASS_COLUMNS)
    assert "sha256" not in SHOWN_PASS_COLUMNS  # not repeated on every row


def test_the_speed_view_opens_above_the_operating_speed(file_result):
    from pipeline.outputs.pass_view import file_views
    from pipeline.outputs.rerun.layout import speed_top_rad_s

    fr = file_result if file_result.views else type(file_result)(
        **{**file_result.__dict__, "views": tuple(file_views(file_result))})
    fastest = max(w.omega_max_rad_s for w in fr.views)
    assert fastest > 0
    assert speed_top_rad_s(fr) > 1.05 * fastest  # the operating speed clear of the edge

"""What the site engineer reads: one count of warnings everywhere, no code in
them, no k1 headline without a k1, lanes not read as softening, soft spots
located."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import rerun as rr

from pipeline.numeric import numeric_warnings
from pipeline.outputs import terminal
from pipeline.outputs.lanes import pass_lanes
from pipeline.outputs.report.page import _section_pieces, section_data
from pipeline.outputs.report.story import advice_lines, story_lanes
from pipeline.outputs.report.track import track_title
from pipeline.outputs.rerun import log as rerun_log
from pipeline.outputs.tables.summary import input_entry
from pipeline.outputs.warning_lines import warning_lines
from pipeline.results.diagnostic import Diagnostic
from tests.outputs.rerun.test_rerun_log import read_entity

SAMPLES = Path(__file__).resolve().parents[2] / "data_samples"


def _noisy(fr):
    """``fr`` with near-identical warnings on each pass, as a lot on varying soil
    gives (they differ only in their numbers), and a file-level one."""
    varies = [f"{fr.source}: pass {p.result.pass_no}: k1 along the pass varies from "
              f"{8 + 0.1 * p.result.pass_no:.1f} to 12.0 MN/m, 2.{p.result.pass_no} x its track's "
              "short-lag noise (0.31 %) where even soil stays below 1.15: the soil varies "
              "along the lane (see k1_track)"
              for p in fr.passes]
    said = [Diagnostic(text, fr.source) for text in
            (*varies, f"{fr.source}: drum_accel: 2 samples masked")]
    return dataclasses.replace(fr, diagnostics=(*fr.diagnostics, *said))


def test_warning_counts_are_the_same_everywhere(file_result, tmp_path):
    rr.set_strict_mode(True)
    fr = _noisy(file_result)
    n = len(warning_lines(fr.warnings, fr.source))
    assert n < len(fr.warnings)  # one line per cause
    entry = input_entry(fr, "x.rrd")
    assert len(entry["warnings"]) == n
    assert f"; {n} warnings, worst:" in terminal.input_line(1, 1, entry)
    data = section_data(next(_section_pieces(fr, [p.result.row for p in fr.passes])))
    assert data["n_warnings"] == n and len(data["warning_lines"]) == n
    path = tmp_path / "x.rrd"
    rerun_log.write_rrd(path, fr)
    ((doc,),) = read_entity(path, "/warnings", static=True)["TextDocument:text"]
    assert doc.startswith(f"**{n} warnings**")
    assert doc.count("\n- ") == n


def test_no_code_path_or_library_message_in_a_warning():
    told: list[str] = []
    with numeric_warnings(told.append, "run.mcap: pass 2 (t=10.0 s): order tracking"):
        np.exp(np.array([1e4]))
        np.log(np.zeros(1))
    assert len(told) == 2
    for w in told:
        assert not re.search(r"\.py\b|:\d+\b|encountered|pipeline/|numpy/", w), w
    assert any("too large" in w for w in told) and any("zero" in w for w in told)


def test_a_pass_without_k1_has_no_k1_headline(file_result):
    p = file_result.passes[1]
    assert p.result.status == "not_identifiable"
    tr = SimpleNamespace(t_s=np.arange(20.0), k1_n_per_m=np.full(20, 3e7),
                         k1_low_n_per_m=np.full(20, 2.7e7), k1_high_n_per_m=np.full(20, 3.4e7),
                         evidence="amplitude", basis="sweep", flag=np.full(20, "good"))
    p = dataclasses.replace(p, result=dataclasses.replace(p.result, track=tr))
    title = track_title(p)
    assert title.startswith("pass 2 (not_identifiable): no k1 for the pass. Track evidence")
    assert "30.0 MN/m (95 %: 27.0 to 34.0)" in title and "not the pass's k1" in title
    text = "".join(_section_pieces(file_result, [q.result.row for q in file_result.passes]))
    # the file's story names the k1 of its ok pass only
    story = re.search(r'<p class="story">([^<]*)</p>', text).group(1)
    assert "pass 2" not in story


def _lot(file_result, k1s):
    """Six passes over two lanes, in file order lane 1 three times, then lane 2,
    with a drum track whose lanes lie 2 m apart (a 2.1 m drum)."""
    p0 = file_result.passes[0]
    passes, t, e, n = [], [], [], []
    for i, k1 in enumerate(k1s):
        t0 = 20.0 * i
        w = dataclasses.replace(p0.window, index=i + 1, t_start_s=t0, t_end_s=t0 + 15.0)
        row = {**p0.result.row, "pass": i + 1, "k1_n_per_m": k1, "k1_low_n_per_m": 0.97 * k1,
               "k1_high_n_per_m": 1.03 * k1, "k1_rel_std_pass": 0.01, "advice": ""}
        r = dataclasses.replace(p0.result, pass_no=i + 1, row=row, status="ok")
        passes.append(dataclasses.replace(p0, window=w, result=r))
        tt = np.arange(t0, t0 + 15.0, 0.1)
        t.append(tt)
        e.append(tt - t0)  # along the lane
        n.append(np.full(tt.size, 2.0 * (i // 3)))
    track = SimpleNamespace(t_s=np.concatenate(t), drum_e_m=np.concatenate(e),
                            drum_n_m=np.concatenate(n))
    lot = SimpleNamespace(track=track, drum_width_m=2.1)
    return dataclasses.replace(file_result, passes=tuple(passes), lot_map=lot)


def test_a_lane_change_is_not_read_as_softening(file_result):
    fr = _lot(file_result, [12e6, 19e6, 22e6, 12.5e6, 19.5e6, 22.5e6])
    lanes = pass_lanes(fr)
    assert lanes == [1, 1, 1, 2, 2, 2]
    rows = [{**p.result.row, "status": "ok"} for p in fr.passes]
    story = story_lanes(fr, rows, lanes)
    assert "lane 1 (passes 1–3): k1 12.0 → 22.0" in story
    assert "lane 2 (passes 4–6): k1 12.5 → 22.5" in story
    advice = advice_lines(fr, lanes)
    assert len(advice) == 6  # one recommendation a pass
    # pass 4 opens its lane: no fall of -43 % over pass 3
    assert advice[3].startswith("pass 4 (lane 2): first pass of its lane")
    assert not any(re.search(r"-\d+ % over", a) for a in advice)
    # without position: file order, said so
    plain = dataclasses.replace(fr, lot_map=None)
    assert pass_lanes(plain) is None
    assert "in file order" in story_lanes(plain, rows, None)


@pytest.mark.slow
def test_the_soft_spot_is_located_within_its_true_span():
    from pipeline.chain import analyze_file

    truth = json.loads((SAMPLES / "soft_spot.truth.json").read_text())["passes"][0]
    tr = truth["k1_track"]
    t, k = np.asarray(tr["t_s"]), np.asarray(tr["k1_n_per_m"])
    depth = tr["factor"]["depth"]
    soft = k < truth["k1_n_per_m"] * (1 - depth / 2)  # the spot at half depth
    lo, hi = t[soft].min(), t[soft].max()
    fr = analyze_file(str(SAMPLES / "soft_spot.mcap"))
    zones = [re.search(r"soft zone from t=(\S+) to (\S+) s .*?, ([-+]\d+) % ", w)
             for w in fr.passes[0].result.warnings]
    (m,) = [z for z in zones if z]
    a, b, pct = float(m.group(1)), float(m.group(2)), float(m.group(3))
    resolution_s = 0.3  # the track's 10-90 % rise (pipeline.fit.track)
    assert lo - resolution_s <= a < b <= hi + resolution_s
    assert b - a > 0.6 * (hi - lo)  # most of it
    assert -100 * depth - 10 <= pct <= -100 * depth + 10
    assert not any("soft zone" in w for w in fr.passes[1].result.warnings)  # the gradient
    lines = warning_lines(fr.warnings, fr.source)
    assert any("pass 1: soft zone" in w for w in lines)


LIFT = ("running at 42.0 Hz (2521 vpm), 1.84 x the drum-soil resonance (22.8 Hz (1367 vpm)); "
        "the drum lifts off: do not raise the speed; lower the amplitude (eccentric moment) "
        "instead")


def test_a_drum_that_lifts_off_gets_one_recommendation_with_its_gain_whole(file_result):
    fr = _lot(file_result, [12e6, 19e6, 22e6, 12.5e6, 19.5e6, 30e6])
    passes = tuple(dataclasses.replace(p, result=dataclasses.replace(
        p.result, row={**p.result.row, "advice": LIFT})) if p.result.pass_no in (2, 6) else p
        for p in fr.passes)
    advice = advice_lines(dataclasses.replace(fr, passes=passes), pass_lanes(fr))
    for line in (advice[1], advice[5]):
        assert line.count("amplitude") == 1, line
        assert "instead" not in line, line
    # the lane's last pass: its gain keeps its interval, then the call
    assert re.match(r"pass 6 \(lane 2\): pass 6 added \+53\.8 % to k1 over pass 5 "
                    r"\(95 %: \+\d+\.\d to \+\d+\.\d %\): another pass is worthwhile, at a "
                    r"lower amplitude", advice[5]), advice[5]


def test_stiffness_ranges_in_warnings_read_in_mn_per_m():
    from pipeline.outputs.warning_lines import in_mn_per_m

    text = in_mn_per_m("k1 along the pass varies from 8.29e+06 to 1.24e+07 N/m, 2.6 x; "
                       "k1 = 2.5e7 N/m; a rate of 3 N/m/s")
    assert "from 8.29 to 12.4 MN/m, 2.6 x" in text
    assert "k1 = 25 MN/m" in text and "3 N/m/s" in text  # a rate is not a stiffness
    assert "e+0" not in text

"""A logger's rotated files analysed as one recording (contract v3 section 1).

One simulated contract log (three passes with markers, known ``k1``) is
written whole and cut as a rotating logger writes it: (a) between two
passes, (b) inside a pass, (c) into a ROS 2 bag folder of three files (cut
inside two passes, named so that their sort order is not the bag's), (b')
inside a pass with half a second lost between the files, and, to stay apart, (d) two files of different machines and (e) two files 30 s
apart. The joined analyses must give the passes of the whole log: the same
count and statuses, and each ``k1`` within 0.5 % of the same pass unrotated.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import pytest

from pipeline.io.atomic import file_sha256
from pipeline.io.mcap.writer import write_mcap
from pipeline.simulate.profiles import PassSpec
from pipeline.simulate.run import simulate_run
from pipeline.simulate.samples import EPOCH_NS, HOUR_NS, paper_damped
from pipeline.simulate.sensors import SensorSpec
from tests.rotated_logs import cut, write_bag_metadata, write_parts

from .conftest import analyze

#: The goal: a joined pass's k1 against the same pass unrotated.
K1_TOLERANCE = 0.005
#: (cut times (s), file stems) of each rotation, each on its own hour.
ROTATIONS = {
    "between": ([19.5], ["between_0", "between_1"]),  # in the idle between passes 1 and 2
    "inside": ([28.0], ["inside_0", "inside_1"]),  # in pass 2's steady part
    "bag": ([10.0, 28.0], ["bag_8", "bag_9", "bag_10"]),  # inside passes 1 and 2
    # inside pass 2, its 0.5 s between the files lost (the middle part is not written)
    "lost": ([28.0, 28.5], ["lost_0", "lost_x", "lost_1"]),
    "machines": ([19.5], ["machines_0", "machines_1"]),
    "gap": ([19.5], ["gap_0", "gap_1"]),
}


def _recording(t0_ns: int):
    passes = [PassSpec(k1, 0.15, 264.0, idle_before_s=3.0, run_up_s=4.0, steady_s=8.0)
              for k1 in (1.5e7, 3e7, 5e7)]
    rec, _ = simulate_run(paper_damped(), passes, SensorSpec(), seed=2601, t0_ns=t0_ns)
    return rec


def _write_rotation(folder: Path, name: str, hour: int) -> Path:
    cuts, stems = ROTATIONS[name]
    parts = cut(_recording(EPOCH_NS + hour * HOUR_NS), cuts, stems)
    if name == "machines":
        other = dataclasses.replace(paper_damped(), machine_id="second-roller", m1_kg=2100.0)
        parts[1] = dataclasses.replace(parts[1], machine=other)
    if name == "gap":
        parts[1] = dataclasses.replace(parts[1], t0_ns=parts[1].t0_ns + 30 * 10**9)
    if name == "lost":
        del parts[1]
    write_parts(folder / name, parts)
    if name == "bag":
        write_bag_metadata(folder / name, [p.source for p in parts], parts[0].t0_ns)
    return folder / name


def _rows(out: Path) -> list[dict]:
    with open(out / "passes.csv", newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``{name: output folder}`` of the whole log and of each rotation."""
    logs = tmp_path_factory.mktemp("rotated_logs")
    outs = {}
    write_mcap(logs / "whole.mcap", _recording(EPOCH_NS))
    folders = {"whole": logs / "whole.mcap"}
    for hour, name in enumerate(ROTATIONS):
        folders[name] = _write_rotation(logs, name, hour)
    for name, path in folders.items():
        out = tmp_path_factory.mktemp(f"out_{name}")
        proc = analyze(path, "--out", out, "--quiet")
        assert proc.returncode == 0, proc.stderr
        outs[name] = out
    # every rotation in one run, on two workers: each recording as on its own
    out = tmp_path_factory.mktemp("out_all")
    proc = analyze(*(folders[n] for n in ROTATIONS), "--out", out, "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    outs["all"] = out
    return outs


@pytest.mark.parametrize("name", ["between", "inside", "bag", "lost"])
def test_rotated_files_give_the_passes_of_the_whole_log(runs, name):
    whole, joined = _rows(runs["whole"]), _rows(runs[name])
    print(f"\n{name}: {len(joined)} passes joined, {len(whole)} unrotated")
    assert [r["status"] for r in joined] == [r["status"] for r in whole]
    assert {r["source"] for r in joined} == {f"{ROTATIONS[name][1][0]}.mcap"}
    for w, j in zip(whole, joined, strict=True):
        rel = float(j["k1_n_per_m"]) / float(w["k1_n_per_m"]) - 1.0
        print(f"  pass {j['pass']}: {j['status']}, t {j['t_start_s']}..{j['t_end_s']} s, "
              f"k1 {float(j['k1_n_per_m']):.6g} N/m against {float(w['k1_n_per_m']):.6g} "
              f"unrotated ({100 * rel:+.2e} %)")
        assert j["pass"] == w["pass"]
        assert float(j["t_start_s"]) == pytest.approx(float(w["t_start_s"]), abs=1e-3)
        assert float(j["t_end_s"]) == pytest.approx(float(w["t_end_s"]), abs=1e-3)
        assert abs(rel) < K1_TOLERANCE
    assert [p.name for p in runs[name].glob("*.rrd")] == [f"{ROTATIONS[name][1][0]}.rrd"]


@pytest.mark.parametrize("name", ["between", "inside", "bag", "lost"])
def test_summary_names_the_files_and_their_recording(runs, name):
    doc = _summary(runs[name])
    stems = [s for s in ROTATIONS[name][1] if not s.endswith("_x")]
    first = f"{stems[0]}.mcap"
    assert doc["totals"]["inputs"] == 1 and doc["totals"]["files"] == len(stems)
    assert [f["file"] for f in doc["files"]] == [f"{s}.mcap" for s in stems]  # the bag's order
    assert {f["recording"] for f in doc["files"]} == {first}
    (entry,) = doc["inputs"]
    assert entry["source"] == first and entry["rrd"] == f"{stems[0]}.rrd"
    spans = [(f["t_start_s"], f["t_end_s"]) for f in entry["files"]]
    assert spans[0][0] == 0.0 and all(a[1] <= b[0] + 1e-3 for a, b in zip(spans, spans[1:], strict=False))
    for f in doc["files"]:
        assert f["sha256"] == file_sha256(f["path"])


@pytest.mark.parametrize(("name", "why"), [("machines", "machine differs"),
                                           ("gap", "30.0 s after the last of gap_0.mcap")])
def test_files_that_are_not_a_rotation_stay_apart(runs, name, why):
    doc = _summary(runs[name])
    stems = ROTATIONS[name][1]
    assert [e["source"] for e in doc["inputs"]] == [f"{s}.mcap" for s in stems]
    assert [f["recording"] for f in doc["files"]] == [f"{s}.mcap" for s in stems]
    apart = doc["inputs"][1]["kept_apart"]
    print(f"\n{name}: {apart}")
    assert len(apart) == 1 and apart[0].startswith(f"{stems[1]}.mcap: ") and why in apart[0]
    # the first file's passes are those of the whole log before the cut
    assert [r["source"] for r in _rows(runs[name])].count(f"{stems[0]}.mcap") == 1


def test_a_run_of_every_rotation_on_two_workers_matches_each_alone(runs):
    together = _rows(runs["all"])
    alone = [r for name in ROTATIONS for r in _rows(runs[name])]
    assert sorted(map(_key, together)) == sorted(map(_key, alone))
    assert _summary(runs["all"])["totals"]["inputs"] == 8  # 4 joined, 2 + 2 apart


def test_samples_lost_between_files_are_dropped_and_named(runs):
    (entry,) = _summary(runs["lost"])["inputs"]
    lost = [w for w in entry["warnings"] if "missing between lost_0.mcap and lost_1.mcap" in w]
    assert len(lost) == 3 and all("500 sample(s) (0.500 s)" in w for w in lost)


def _key(row: dict) -> tuple:
    return row["source"], row["pass"], row["status"], row["k1_n_per_m"], row["t_start_s"]


@pytest.fixture(scope="module")
def lot_runs(tmp_path_factory):
    """A simulated lot with GNSS, written without pass markers (passes from the
    speed pickup), whole and cut into three files: between passes 3 and 4 and
    inside pass 5."""
    from pipeline.simulate.samples import _small_lot

    rec, _ = _small_lot()
    t = [m.t_s for m in rec.pass_markers]
    cuts_s = [0.5 * (t[5] + t[6]), 0.5 * (t[8] + t[9])]
    logs = tmp_path_factory.mktemp("lot_logs")
    write_mcap(logs / "lot.mcap", rec, pass_markers=False)
    write_parts(logs / "rotated", cut(rec, cuts_s, ["lot_0", "lot_1", "lot_2"]),
                pass_markers=False)
    outs = {}
    for name, path in (("whole", logs / "lot.mcap"), ("rotated", logs / "rotated")):
        outs[name] = tmp_path_factory.mktemp(f"lot_{name}")
        proc = analyze(path, "--out", outs[name], "--quiet")
        assert proc.returncode == 0, proc.stderr
    return outs


def test_a_rotated_lot_gives_the_passes_and_map_of_the_whole_log(lot_runs):
    whole, joined = _rows(lot_runs["whole"]), _rows(lot_runs["rotated"])
    print(f"\nlot: {len(joined)} passes joined ({sum(r['status'] == 'ok' for r in joined)} ok), "
          f"{len(whole)} unrotated")
    assert [r["status"] for r in joined] == [r["status"] for r in whole]
    worst = max(abs(float(j["k1_n_per_m"]) / float(w["k1_n_per_m"]) - 1.0)
                for w, j in zip(whole, joined, strict=True))
    print(f"  largest k1 difference {100 * worst:.2e} %")
    assert worst < K1_TOLERANCE
    maps = [_summary(lot_runs[n])["inputs"][0]["map"] for n in ("whole", "rotated")]
    print(f"  map: {maps[1]['cells']} cells against {maps[0]['cells']}")
    assert maps[1]["cells"] == maps[0]["cells"]
    assert maps[1]["k1_mean_n_per_m"] == pytest.approx(maps[0]["k1_mean_n_per_m"], rel=1e-4)

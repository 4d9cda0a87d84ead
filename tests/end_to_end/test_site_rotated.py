"""A site over two runs of rotated logs, two machines of different drum width and
mass on one soil: ``analyze RUN1 --out DIR``, then ``analyze RUN2 --out DIR
--resume``, against the simulator's truth, against one run over every file and
against the logs unrotated.

The recordings (the soil and lot of ``test_site.py``):

- roller A on day 1 (3 lanes, 3 passes each), rotated inside its 5th pass;
  both files come with the evening's copy (run 1);
- roller B on the evening of day 1 (4 lanes, 1 pass each), rotated inside its
  2nd pass; the evening's copy takes the file the logger had closed (run 1),
  the next morning's the one it still wrote (run 2): a new file that
  continues a recording the site holds;
- roller B on day 2 (4 lanes, 1 pass each), rotated inside its 3rd pass (run 2).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import shutil
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipeline.io.mcap.writer import write_mcap
from pipeline.simulate.lot_run import lot_machine
from pipeline.simulate.lot_site import SiteRun, simulate_site
from pipeline.simulate.samples import EPOCH_NS, HOUR_NS, heavy_roller, paper_damped
from pipeline.simulate.sensors import SensorSpec
from tests.rotated_logs import cut, write_parts

from .conftest import analyze
from .test_site import SOIL, SPEC, SPEC_B, _ic, _inside_lanes, _lot_file

#: The goal: a pass cut by a rotation against the same pass unrotated.
K1_TOLERANCE = 0.005
A_ID, B_ID = "bratu-case-study-damped", "heavy-roller-sim"
SPEC_B1 = dataclasses.replace(SPEC_B, passes_per_lane=1)
#: Per recording: its file stems, the pass (from 1) each rotation cuts in its
#: middle, and the run each file comes with.
ROTATED = {
    "roller_a_day1": (["roller_a_day1_0", "roller_a_day1_1"], [5], [1, 1]),
    "roller_b_day1": (["roller_b_day1_0", "roller_b_day1_1"], [2], [1, 2]),
    "roller_b_day2": (["roller_b_day2_0", "roller_b_day2_1"], [3], [2, 2]),
}


def _runs() -> list[SiteRun]:
    a = lot_machine(paper_damped(), SPEC)
    b = dataclasses.replace(lot_machine(heavy_roller(), SPEC_B1, drum_radius_m=0.6),
                            machine_id=B_ID)
    w = 2 * np.pi * 30.0
    return [SiteRun(a, SPEC, EPOCH_NS + 10 * HOUR_NS, "roller_a_day1_0.mcap"),
            SiteRun(b, SPEC_B1, EPOCH_NS + 17 * HOUR_NS, "roller_b_day1_0.mcap",
                    omega_op_rad_s=w),
            SiteRun(b, SPEC_B1, EPOCH_NS + 32 * HOUR_NS, "roller_b_day2_0.mcap",
                    omega_op_rad_s=w)]


def _timed(*args) -> float:
    t = time.monotonic()
    proc = analyze(*args, "--quiet")
    assert proc.returncode == 0, proc.stderr
    return time.monotonic() - t


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """``(out, one, whole, truths, cuts, seconds, kept, moved)``: the two runs'
    folder, one run over every file, the logs unrotated, the truth per
    recording, the rotations' times (recording, s), the runs' wall times, the
    store files of run 1 that run 2 left untouched, and the site of run 1
    given roller B's evening file after run 1's files moved."""
    logs = tmp_path_factory.mktemp("rotated_site_logs")
    recs, truths, _ = simulate_site(_runs(), SOIL, SensorSpec(accel_rate_hz=500.0), seed=2727)
    cuts = []
    (logs / "whole").mkdir()
    for rec, t, (stems, passes, runs) in zip(recs, truths, ROTATED.values(), strict=True):
        drives = [t.lot.drives[p - 1] for p in passes]
        at = [0.5 * (d.vibration_start_s + d.vibration_end_s) for d in drives]
        cuts += [(f"{stems[0]}.mcap", s) for s in at]
        write_mcap(logs / "whole" / f"{stems[0]}.mcap", rec, encoding="protobuf",
                   compression="zstd")
        for part, run in zip(cut(rec, at, stems), runs, strict=True):
            write_parts(logs / f"run{run}", [part], encoding="protobuf", compression="zstd")
    lot = logs / "lot.geojson"
    _lot_file(lot, SPEC)
    out, one, whole = (tmp_path_factory.mktemp(n) for n in ("two_runs", "one_run", "whole"))
    seconds = {"run1": _timed(logs / "run1", "--out", out, "--lot", lot)}
    moved = tmp_path_factory.mktemp("files_moved") / "out"
    shutil.copytree(out, moved)  # the site after run 1, for run 2 once run 1's files moved
    before = {p: p.stat().st_mtime_ns for p in (out / "site").rglob("*.parquet")}
    seconds["run2"] = _timed(logs / "run2", "--out", out, "--resume", "--lot", lot)
    seconds["one"] = _timed(logs / "run1", logs / "run2", "--out", one, "--lot", lot)
    _timed(logs / "whole", "--out", whole, "--lot", lot)
    kept = {p for p, t in before.items() if p.exists() and p.stat().st_mtime_ns == t}
    (logs / "run1").rename(logs / "run1_moved")
    alone = analyze(logs / "run2" / "roller_b_day1_1.mcap", "--out", moved, "--resume",
                    "--quiet")
    assert alone.returncode == 0, alone.stderr
    return out, one, whole, truths, cuts, seconds, kept, moved


def test_a_continuation_whose_stored_files_moved_is_analysed_alone(site):
    moved = site[-1]
    doc = json.loads((moved / "summary.json").read_text())
    run = doc["site"]["run"]
    (why,) = run["not_continued"]
    print(f"\nstored files moved: {why}")
    assert why["source"] == "roller_b_day1_1.mcap" and why["recording"] == "roller_b_day1_0.mcap"
    assert "roller_b_day1_0.mcap at its stored path" in why["reason"]
    assert why["reason"].endswith("it is not there: analysed alone")
    assert run["continued"] == [] and run["analysed"] == ["roller_b_day1_1.mcap"]
    assert run["resumed"] == ["roller_a_day1_0.mcap", "roller_b_day1_0.mcap"]


def _rows(out) -> list[dict]:
    with open(out / "passes.csv", newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_the_second_run_joins_the_continued_recording_and_keeps_the_rest(site):
    out, _, _, _, _, seconds, kept, _ = site
    doc = json.loads((out / "summary.json").read_text())
    run = doc["site"]["run"]
    print(f"\nrun 1 {seconds['run1']:.1f} s, run 2 {seconds['run2']:.1f} s, one run over "
          f"every file {seconds['one']:.1f} s; run 2: {run}")
    assert run["resumed"] == ["roller_a_day1_0.mcap"]
    assert run["analysed"] == ["roller_b_day1_0.mcap", "roller_b_day2_0.mcap"]
    assert run["analysed_again"] == [] and run["not_continued"] == []
    assert run["continued"] == [{"source": "roller_b_day1_1.mcap",
                                 "recording": "roller_b_day1_0.mcap",
                                 "files": ["roller_b_day1_0.mcap", "roller_b_day1_1.mcap"]}]
    assert [[f["file"] for f in e["files"]] for e in doc["inputs"]] == [
        [f"{s}.mcap" for s in stems] for stems, _, _ in ROTATED.values()]
    # roller A's store files are those run 1 wrote; roller B's first file's are gone
    names = {p.stem for p in kept}
    shas = {e["source"]: e["sha256"] for e in doc["inputs"]}
    assert shas["roller_a_day1_0.mcap"] in names and shas["roller_b_day1_0.mcap"] not in names
    stored = {p.stem for p in (out / "site").rglob("*.parquet")}
    assert stored == set(shas.values())
    days = sorted(p.name for p in (out / "site" / "cell_passes").iterdir())
    assert days == ["day=2026-06-01", "day=2026-06-02"]


def test_two_runs_equal_one_run_over_every_file(site):
    out, one, *_ = site
    for name in ("passes.csv", "cells_ic.csv", "cells.geojson"):
        assert (out / name).read_bytes() == (one / name).read_bytes(), name
    a = json.loads((out / "summary.json").read_text())["site"]
    b = json.loads((one / "summary.json").read_text())["site"]
    assert a["map"] == b["map"] and a["lots"] == b["lots"]


def test_passes_cut_by_a_rotation_are_the_passes_unrotated(site):
    out, _, whole, _, cuts, *_ = site
    joined, alone = _rows(out), _rows(whole)
    assert [(r["source"], r["pass"], r["status"]) for r in joined] == \
        [(r["source"], r["pass"], r["status"]) for r in alone]
    worst = max(abs(float(j["k1_n_per_m"]) / float(w["k1_n_per_m"]) - 1)
                for j, w in zip(joined, alone, strict=True) if w["k1_n_per_m"])
    print(f"\n{len(joined)} passes as unrotated; largest k1 difference {100 * worst:.2e} %")
    for source, t_cut in cuts:
        (j,) = [r for r in joined if r["source"] == source
                and float(r["t_start_s"]) < t_cut < float(r["t_end_s"])]
        (w,) = [r for r in alone if r["source"] == source and r["pass"] == j["pass"]]
        rel = float(j["k1_n_per_m"]) / float(w["k1_n_per_m"]) - 1
        print(f"  {source} pass {j['pass']} cut at {t_cut:.1f} s: {j['status']}, k1 "
              f"{float(j['k1_n_per_m']):.6g} N/m, unrotated {float(w['k1_n_per_m']):.6g} "
              f"({100 * rel:+.2e} %)")
        assert j["status"] == "ok" and abs(rel) < K1_TOLERANCE
    assert worst < K1_TOLERANCE


def test_pass_count_and_last_k1_against_the_truth(site):
    out, _, _, truths, *_ = site
    c = pq.read_table(out / "cells.parquet").to_pydict()
    e, n = np.array(c["easting_m"]), np.array(c["northing_m"])
    per_run = [t.truth_cells(e, n) for t in truths]
    inside = _inside_lanes(truths, e, n)
    exact = np.array(c["pass_count"]) == sum(t["pass_count"] for t in per_run)
    share = 100 * exact[inside].mean()
    print(f"\nrotated site: pass count exact in {share:.2f} % of {inside.sum()} cells inside "
          "the lanes")
    assert share >= 99.0
    ic = _ic(out)
    run_of = {f"{stems[0]}.mcap": k for k, (stems, _, _) in enumerate(ROTATED.values())}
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
    print(f"rotated site: last k1 RMS {100 * rms:.2f} % over {len(err)} cells")
    assert len(err) > 0.5 * inside.sum() and rms <= 0.05


def test_the_two_machines_agree_on_the_modulus(site):
    out, *_ = site
    last: dict[tuple[int, str], tuple[float, ...]] = {}
    settled = set()  # cells whose roller A value is from their 3rd pass or later
    for (cid, p), r in sorted(_ic(out).items()):
        if r["modulus_mn_per_m2"]:
            last[(cid, r["machine_id"])] = tuple(float(r[k]) for k in (
                "modulus_mn_per_m2", "modulus_low_mn_per_m2", "modulus_high_mn_per_m2"))
            if r["machine_id"] == A_ID:
                (settled.add if p >= 3 else settled.discard)(cid)
    shared = sorted({c for c, m in last if m == A_ID} & {c for c, m in last if m == B_ID}
                    & settled)
    d, tol = [], []
    for cid in shared:
        (ea, la, ha), (eb, lb, hb) = last[(cid, A_ID)], last[(cid, B_ID)]
        sa, sb = np.log(ha / la) / (2 * 1.96), np.log(hb / lb) / (2 * 1.96)
        d.append(abs(np.log(ea / eb)))
        tol.append(1.96 * np.hypot(sa, sb))
    d, tol = np.array(d), np.array(tol)
    share = 100 * float((d <= tol).mean())
    print(f"\nrotated site: modulus of the two machines agrees in {share:.1f} % of {d.size} "
          f"shared cells; |d ln E| median {np.median(d):.3f}, p95 {np.percentile(d, 95):.3f} "
          f"(tolerance median {np.median(tol):.3f})")
    assert d.size > 100 and share >= 95.0

"""``analyze`` over the sample logs: exit codes, tables, summary, recordings, report."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import rerun as rr

from pipeline import __version__
from pipeline.results.fit import CONTRACT_COLUMNS, STATUSES
from tests.end_to_end.conftest import analyze, log_files

RERUN = Path(sys.executable).with_name("rerun")


def _rows(out: Path) -> list[dict]:
    with open(out / "passes.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def _scalars(path: Path, entity: str) -> np.ndarray:
    vals = []
    for c in rr.chunk.RrdReader(str(path)).stream().filter(content=entity,
                                                            is_static=False).to_chunks():
        vals += [v[0] for v in c.to_record_batch().to_pydict()["Scalars:scalars"]]
    return np.array(vals, dtype=float)


def test_unreadable_input_fails_the_run_but_not_the_others(serial_run, samples_dir, bad_input):
    out, proc = serial_run
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "garbage.mcap" in proc.stderr  # the reason is printed, naming the file
    doc = _summary(out)
    by_source = {e["source"]: e for e in doc["inputs"]}
    bad = by_source["garbage.mcap"]
    assert bad["status"] == "failed" and "garbage.mcap" in bad["reason"]
    assert bad["sha256"] == hashlib.sha256(bad_input.read_bytes()).hexdigest()
    logs = log_files(samples_dir)
    assert len(doc["inputs"]) == len(logs) + 1
    for p in logs:
        e = by_source[p.name]
        assert e["status"] == "read", e["reason"]
        assert e["sha256"] == hashlib.sha256(p.read_bytes()).hexdigest()
        assert e["pipeline_version"] == __version__
        assert e["parameters"]["machine"]["m1_kg"] > 0 and e["parameters"]["machine_source"]
    assert doc["totals"]["failed"] == 1 and doc["totals"]["read"] == len(logs)
    assert any("garbage.mcap" in w for w in doc["warnings"])


def test_exit_zero_when_every_input_is_read(tmp_path, samples_dir):
    small = min(log_files(samples_dir), key=lambda p: p.stat().st_size)
    proc = analyze(small, "--out", tmp_path / "o", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # --quiet
    assert (tmp_path / "o" / f"{small.stem}.rrd").is_file()


def test_tables_follow_the_contract(serial_run, samples_dir):
    out, _ = serial_run
    rows = _rows(out)
    with open(out / "passes.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert tuple(header[: len(CONTRACT_COLUMNS)]) == CONTRACT_COLUMNS
    table = pq.read_table(out / "passes.parquet")
    assert table.column_names == header
    assert table.num_rows == len(rows) == _summary(out)["totals"]["passes"]
    sources = [e.name for e in log_files(samples_dir)]
    assert {r["source"] for r in rows} <= set(sources)
    for r in rows:
        assert r["status"] in STATUSES
        if r["status"] != "ok":
            # contract v2: an honest wide interval when not identifiable, and a
            # model_misfit's k1 with an interval covering both ends of the pass
            assert r["k1_n_per_m"] == "" or r["status"] in ("not_identifiable", "model_misfit")
            assert r["message"], r
            if r["k1_n_per_m"] != "":
                assert float(r["k1_low_n_per_m"]) <= float(r["k1_n_per_m"]) <= float(
                    r["k1_high_n_per_m"])
        else:
            assert float(r["k1_low_n_per_m"]) <= float(r["k1_n_per_m"]) <= float(
                r["k1_high_n_per_m"])
    # empty k1 is null in parquet, not NaN or 0
    k1 = table.column("k1_n_per_m").to_pylist()
    assert all(v is None or (math.isfinite(v) and v > 0) for v in k1)
    assert [r["k1_n_per_m"] == "" for r in rows] == [v is None for v in k1]


def test_statuses_and_k1_against_ground_truth(serial_run, samples_dir):
    out, _ = serial_run
    rows = {(r["source"], int(r["pass"])): r for r in _rows(out)}
    checked = 0
    for log in log_files(samples_dir):
        truth_file = log.with_name(log.stem + ".truth.json")
        if not truth_file.is_file():
            continue
        for tp in json.loads(truth_file.read_text())["passes"]:
            r = rows[(log.name, tp["index"])]
            assert r["status"] == tp["expected_status"], (log.name, tp["index"], r["message"])
            if tp["expected_status"] == "ok":
                rel = float(r["k1_n_per_m"]) / tp["k1_n_per_m"] - 1
                assert abs(rel) < 0.03, (log.name, tp["index"], rel)
                checked += 1
    assert checked >= 3


def test_workers_and_rerun_give_identical_tables(serial_run, parallel_run):
    (a, pa), (b, pb) = serial_run, parallel_run
    assert pa.returncode == pb.returncode == 1
    for name in ("passes.csv", "passes.parquet"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    sa, sb = _summary(a), _summary(b)
    for doc in (sa, sb):
        doc.pop("run")
    assert sa == sb


def test_one_recording_per_input_read_back(serial_run, samples_dir):
    out, _ = serial_run
    rrds = sorted(out.glob("*.rrd"))
    assert {p.stem for p in rrds} == {p.stem for p in log_files(samples_dir)} | {"garbage"}
    r = subprocess.run([str(RERUN), "rrd", "verify", *map(str, rrds)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = _rows(out)
    for log in log_files(samples_dir):
        rrd = out / f"{log.stem}.rrd"
        mine = [r for r in rows if r["source"] == log.name]
        entities = {str(c.entity_path) for c in rr.chunk.RrdReader(str(rrd)).stream().to_chunks()}
        for e in ("/accel/drum", "/speed/omega", "/amplitude/drum_x1_mm", "/indicators/cmv",
                  "/compaction/k1_mn_per_m", "/roller/drum", "/log",
                  "/spectrogram/drum_accel/image"):
            assert e in entities, (log.name, e)
        # a pass without a sweep (its k1 stands on the phase pulse) has no response curve
        swept = [r for r in mine if r.get("k1_evidence") != "pulse"]
        assert {f"/response_plot/pass_{r['pass']}/ticks" for r in swept} <= entities
        # every pass with a stiffness track has it in the viewer
        tracked = [r for r in mine if r.get("k1_track_points") not in ("", "0", None)]
        assert {f"/k1_track/pass_{r['pass']}/k1" for r in tracked} <= entities, log.name
        k1 = _scalars(rrd, "/compaction/k1_mn_per_m")
        want = np.array([float(r["k1_n_per_m"]) / 1e6 if r["k1_n_per_m"] else np.nan
                         for r in mine])
        np.testing.assert_allclose(k1, want, rtol=1e-9)
        texts = [t[0] for c in rr.chunk.RrdReader(str(rrd)).stream().filter(
            content="/log").to_chunks() for t in c.to_record_batch().to_pydict()["TextLog:text"]]
        for r in mine:
            assert any(t.startswith(f"pass {r['pass']}: {r['status']}") for t in texts)
    assert not list(out.glob(".*.tmp"))


def test_report_is_self_contained(serial_run):
    out, _ = serial_run
    text = (out / "report.html").read_text()
    assert not re.search(r"https?://", text)
    assert len(re.findall(r'src="data:image/png;base64,', text)) >= 2
    assert "garbage.mcap" in text and "Cannot be read" in text


def test_resume_skips_finished_inputs(tmp_path, serial_run, samples_dir, bad_input):
    import shutil

    src, _ = serial_run
    out = tmp_path / "resumed"
    shutil.copytree(src, out)
    victim = min(log_files(samples_dir), key=lambda p: p.stat().st_size)
    sha = hashlib.sha256(victim.read_bytes()).hexdigest()
    (out / ".done" / f"{sha}.json").unlink()  # as if killed before it finished
    kept = {p.name: p.stat().st_mtime_ns for p in out.glob("*.rrd") if p.stem != victim.stem}
    proc = analyze(samples_dir, bad_input, "--out", out, "--resume", "--quiet")
    assert proc.returncode == 1
    for name in ("passes.csv", "passes.parquet"):
        assert (out / name).read_bytes() == (src / name).read_bytes()
    # finished inputs were not redone (the unreadable one is always retried)
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.rrd")
            if p.stem not in (victim.stem, "garbage")} == {
        k: v for k, v in kept.items() if not k.startswith("garbage")}
    assert (out / ".done" / f"{sha}.json").is_file()


@pytest.mark.parametrize("args", [("--workers", "1"), ("--workers", "2")])
def test_interrupt_stops_cleanly_with_a_summary(tmp_path, samples_dir, args):
    import signal
    import time

    out = tmp_path / "int"
    cmd = [sys.executable, "-m", "pipeline", "analyze", str(samples_dir), "--out", str(out),
           "--quiet", *args]
    # a job started in the background may inherit SIGINT ignored; a user's Ctrl-C is not
    proc = subprocess.Popen(cmd, cwd=Path(__file__).resolve().parents[2],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if list((out / ".done").glob("*.json")) if (out / ".done").is_dir() else []:
            break
        time.sleep(0.1)
    assert proc.poll() is None, "finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    doc = _summary(out)
    assert doc["run"]["complete"] is False and doc["run"]["not_run"]
    assert len(doc["inputs"]) + len(doc["run"]["not_run"]) == len(log_files(samples_dir))
    assert len(list(out.glob("*.rrd"))) == len(doc["inputs"])
    assert not list(out.glob(".*.tmp"))

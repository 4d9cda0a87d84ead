"""``live`` beside a logger: a sample log replayed as a logger writes it.

The replay (:mod:`pipeline.live.replay`) writes 64 KiB zstd chunks at five or
more times the log's pace, rotating its files; ``python -m pipeline live``
follows the folder in a subprocess while this test reads ``passes.csv`` and
``k1_track_open.csv`` every 50 ms. Checked: each pass's row appears within
seconds of the chunk holding the pass's end reaching the file, and the open
pass's track points within seconds of the chunk holding their drum samples,
with the flags and, within its interval, the ``k1`` of the final track; the
tables are whole at every read and never hold a pass twice, ``live`` ends
with exit code 0 on ``--idle-exit``, its final tables equal ``analyze`` of
the same files, and a run killed and restarted on the same folder announces
no pass twice.
"""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from pipeline.live.replay import Replay
from pipeline.live.watch import OpenTrackWatcher, open_against_final, track_latencies, utc_ns

from .conftest import REPO, analyze

#: The median latency asked for on a 2-core machine; the test allows some
#: slack for a machine busy with other work.
LATENCY_GOAL_S = 2.0
LATENCY_LIMIT_S = 4.0


def _start_live(src: Path, out: Path, log: Path, idle_s: float = 3.0) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "pipeline", "live", str(src), "--out", str(out),
           "--idle-exit", str(idle_s)]
    fh = open(log, "w")  # noqa: SIM115 - closed with the process
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=fh, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    proc.log_file = fh
    deadline = time.monotonic() + 60
    while "following" not in log.read_text():
        assert proc.poll() is None, log.read_text()
        assert time.monotonic() < deadline, "live did not start"
        time.sleep(0.05)
    return proc


class _Watcher:
    """Reads ``passes.csv`` every 50 ms: when each (source, pass) first
    appeared, its row, and whether any read saw a pass twice or a torn file."""

    def __init__(self, out: Path) -> None:
        self.path = out / "passes.csv"
        self.first: dict[tuple[str, int], float] = {}
        self.rows: dict[tuple[str, int], dict] = {}
        self.duplicates: list[tuple[str, int]] = []
        self.torn = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.is_set():
            self.read()
            time.sleep(0.05)

    def read(self) -> None:
        try:
            text = self.path.read_text()
        except FileNotFoundError:
            return
        now = time.monotonic()
        try:
            rows = list(csv.DictReader(io.StringIO(text)))
        except csv.Error:
            self.torn += 1
            return
        if text and not text.endswith("\n"):
            self.torn += 1
        keys = [(r["source"], int(r["pass"])) for r in rows]
        self.duplicates += [k for k in set(keys) if keys.count(k) > 1]
        for k, r in zip(keys, rows, strict=True):
            self.first.setdefault(k, now)
            self.rows.setdefault(k, r)

    def close(self) -> None:
        self.stop.set()
        self.thread.join()
        self.read()


def latencies(watch: _Watcher, replay: Replay, src: Path) -> dict[tuple[str, int], float]:
    """Per pass seen live: seconds from the chunk holding its end reaching the
    file to its row in ``passes.csv``."""
    out = {}
    for key, row in watch.rows.items():
        path, t_end = str(src / key[0]), utc_ns(row["t_end_utc"])
        flushed = next((t for t, f, last in replay.flushes if f == path and last >= t_end),
                       None)
        if flushed is None:  # a row of the final analysis: the rotated files joined
            continue
        out[key] = watch.first[key] - flushed
    return out


def _finish(proc: subprocess.Popen, timeout: float = 120) -> str:
    try:
        proc.wait(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.log_file.close()
    return Path(proc.log_file.name).read_text()


@pytest.fixture(scope="module")
def rotated_run(tmp_path_factory, samples_dir):
    """The paper's compaction run replayed at 5x into a folder, a new file
    every 45 s of log, followed by ``live`` until it idles (at 5x a pass's
    steady part lasts about 2.5 s: time for a few provisional tracks)."""
    tmp = tmp_path_factory.mktemp("live_rotated")
    src, out = tmp / "logger", tmp / "out"
    src.mkdir()
    proc = _start_live(src, out, tmp / "live.log")
    watch, track = _Watcher(out), OpenTrackWatcher(out)
    replay = Replay(samples_dir / "paper_compaction_run.mcap", src, speed=5.0, rotate_s=45.0)
    replay.run()
    text = _finish(proc)
    watch.close()
    track.close()
    return {"src": src, "out": out, "proc": proc, "log": text, "watch": watch,
            "track": track, "replay": replay}


def test_live_ends_cleanly_on_idle(rotated_run):
    assert rotated_run["proc"].returncode == 0, rotated_run["log"]
    assert not (rotated_run["out"] / ".live").exists()
    # the logger's rotated files are one recording: one .rrd, named after the first
    first = sorted(rotated_run["replay"].files)[0]
    assert (rotated_run["out"] / (Path(first).stem + ".rrd")).is_file()


def test_live_rows_arrive_within_seconds(rotated_run):
    watch = rotated_run["watch"]
    lat = latencies(watch, rotated_run["replay"], rotated_run["src"])
    assert len(lat) == 4, rotated_run["log"]
    median = statistics.median(lat.values())
    print(f"latency per pass (s): {sorted(round(v, 2) for v in lat.values())}, "
          f"median {median:.2f} (goal {LATENCY_GOAL_S})")
    assert median <= LATENCY_LIMIT_S
    assert watch.torn == 0 and watch.duplicates == []
    # one line per finished pass, each once
    lines = [ln for ln in rotated_run["log"].splitlines() if " pass " in ln and ": ok" in ln]
    assert len(lines) == 4, rotated_run["log"]


def test_live_open_pass_tracked_before_it_ends(rotated_run):
    """The open passes' provisional track: within seconds of the drum samples,
    and, against the final tables, the same flags and ``k1`` within the final
    interval; the final passes' statuses as the provisional rows'."""
    track, out = rotated_run["track"], rotated_run["out"]
    lat = track_latencies(track, rotated_run["replay"].flushes)
    assert len(lat) >= 100, rotated_run["log"]
    median = statistics.median(lat)
    print(f"track point latency (s): median {median:.2f}, max {max(lat):.2f} "
          f"over {len(lat)} points (goal {LATENCY_GOAL_S})")
    assert median <= LATENCY_LIMIT_S
    assert track.torn == 0
    n = open_against_final(track, out / "k1_track.csv")
    print(f"provisional against final: {n}")
    assert n["matched"] >= 0.9 * n["points"]
    assert n["inside"] == n["matched"]
    # on the finished passes' basis a point keeps its flag; on the prior (no
    # pass finished yet) its wider interval may call weak what the pass's own
    # sweep then finds good
    assert set(n["flag_changes"]) <= {"weak->good (prior)"}, n
    assert n["same_flag"] >= n["matched"] // 2
    final = {(r["t_start_utc"], r["status"])
             for r in csv.DictReader(io.StringIO((out / "passes.csv").read_text()))}
    live = {(r["t_start_utc"], r["status"]) for r in rotated_run["watch"].rows.values()}
    assert live <= final
    assert not (out / "k1_track_open.csv").exists()


def _summary(path: Path) -> dict:
    doc = json.loads(path.read_text())
    doc.pop("run", None)
    return doc


def test_live_final_tables_equal_analyze(rotated_run, tmp_path):
    out, ref = rotated_run["out"], tmp_path / "ref"
    proc = analyze(rotated_run["src"], "--out", ref)
    assert proc.returncode == 0, proc.stderr
    for name in ("passes.csv", "k1_track.csv"):
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name
    for name in ("passes.parquet", "k1_track.parquet"):
        assert pq.read_table(out / name).equals(pq.read_table(ref / name)), name
    assert _summary(out / "summary.json") == _summary(ref / "summary.json")


def test_live_resumes_after_kill_without_duplicates(tmp_path, samples_dir):
    """Killed (SIGKILL) once its first pass is in the table, restarted on the
    same folder while the logger goes on: no pass twice, none announced twice."""
    src, out = tmp_path / "logger", tmp_path / "out"
    src.mkdir()
    first = _start_live(src, out, tmp_path / "first.log")
    watch = _Watcher(out)
    replay = Replay(samples_dir / "heavy_roller.mcap", src, speed=6.0)
    th = replay.start()
    deadline = time.monotonic() + 60
    while not watch.first and time.monotonic() < deadline:
        time.sleep(0.05)
    assert watch.first, (tmp_path / "first.log").read_text()
    os.kill(first.pid, signal.SIGKILL)
    text_first = _finish(first)
    second = _start_live(src, out, tmp_path / "second.log")
    th.join()
    text_second = _finish(second)
    watch.close()
    assert second.returncode == 0, text_second
    announced = [ln.split(":")[0] for ln in (text_first + text_second).splitlines()
                 if " pass " in ln and ": ok" in ln]
    assert len(announced) == len(set(announced)) == 3, text_first + text_second
    assert watch.duplicates == [] and watch.torn == 0
    rows = list(csv.DictReader(io.StringIO((out / "passes.csv").read_text())))
    assert [int(r["pass"]) for r in rows] == [1, 2, 3]

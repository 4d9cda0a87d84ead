"""``live`` over a long replay: its memory, its CPU and its provisional track (not a test).

A sample log is played many times over (:class:`pipeline.live.replay.Replay`,
``repeat``) into a folder, a new file every ``--rotate-s`` seconds of log,
while ``python -m pipeline live`` follows it in a subprocess. Its resident
memory and CPU time are sampled from ``/proc`` every half second until it
starts its final analysis (the offline ``analyze``, measured by its own
benchmarks).

    python -m benchmarks.live --hours 1 --speed 60
    python -m benchmarks.live --hours 10 --speed 60
    python -m benchmarks.live --hours 0.1 --speed 1     # CPU at real time

Prints one JSON line: log hours, wall seconds, passes seen live, peak and
last RSS (MB) during the live phase, the CPU share of one core, the load
average, and the open passes' provisional track (``k1_track_open.csv``, read
every 50 ms): the median and 90th percentile of the seconds from the chunk
holding a point's drum sample reaching the file to the point, and the points
against the final ``k1_track.csv`` (same flag, ``k1`` inside the final 95 %
interval). ``--record`` appends the line to ``benchmarks/live.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pipeline.io.atomic import atomic_write_text
from pipeline.live.replay import Replay
from pipeline.live.watch import OpenTrackWatcher, open_against_final, track_latencies

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "data_samples" / "paper_compaction_run.mcap"
SAMPLE_SPAN_S = 91.0  # the sample's messages and the second between plays
TICKS = os.sysconf("SC_CLK_TCK")
RESULTS = REPO / "benchmarks" / "live.json"


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS  # utime + stime


def measure(hours: float, speed: float, rotate_s: float) -> dict:
    """One replay of ``hours`` of log at ``speed``; the figures of ``live``."""
    with tempfile.TemporaryDirectory() as tmp:
        src, out, log = Path(tmp, "logger"), Path(tmp, "out"), Path(tmp, "live.log")
        src.mkdir()
        with open(log, "w") as fh:
            proc = subprocess.Popen(
                [sys.executable, "-m", "pipeline", "live", str(src), "--out", str(out),
                 "--idle-exit", "5"], cwd=REPO, stdout=fh, stderr=subprocess.STDOUT,
                env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
            while "following" not in log.read_text():
                time.sleep(0.1)
            watch = OpenTrackWatcher(out)
            repeat = max(1, round(hours * 3600 / SAMPLE_SPAN_S))
            replay = Replay(SAMPLE, src, speed=speed, rotate_s=rotate_s, repeat=repeat)
            thread = replay.start()
            cpu0, t0 = _cpu_s(proc.pid), time.monotonic()
            peak = last = 0.0
            while "final analysis" not in log.read_text() and proc.poll() is None:
                last = _rss_mb(proc.pid)
                peak = max(peak, last)
                cpu1, t1 = _cpu_s(proc.pid), time.monotonic()
                time.sleep(0.5)
            load = os.getloadavg()
            watch.close()
            thread.join()
            proc.wait(timeout=3600)
        passes = sum(1 for ln in log.read_text().splitlines() if " pass " in ln)
        lat = sorted(track_latencies(watch, replay.flushes))
        agree = open_against_final(watch, out / "k1_track.csv") if (
            out / "k1_track.csv").is_file() else None
    return {"log_h": round(repeat * SAMPLE_SPAN_S / 3600, 3), "speed": speed,
            "rotate_s": rotate_s, "wall_s": round(t1 - t0, 1), "passes_live": passes,
            "rss_peak_mb": round(peak, 1), "rss_last_mb": round(last, 1),
            "cpu_share": round((cpu1 - cpu0) / (t1 - t0), 3),
            "load_avg_1m": round(load[0], 2), "track_points": len(lat),
            "track_latency_median_s": round(statistics.median(lat), 2) if lat else None,
            "track_latency_p90_s": round(lat[int(0.9 * (len(lat) - 1))], 2) if lat else None,
            "open_vs_final": agree, "exit": proc.returncode}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.live")
    p.add_argument("--hours", type=float, default=1.0, help="hours of log to replay")
    p.add_argument("--speed", type=float, default=60.0, help="log seconds per second")
    p.add_argument("--rotate-s", type=float, default=600.0, help="log seconds per file")
    p.add_argument("--record", action="store_true",
                   help="append the result to benchmarks/live.json")
    a = p.parse_args(argv)
    result = measure(a.hours, a.speed, a.rotate_s)
    print(json.dumps(result))
    if a.record:
        runs = json.loads(RESULTS.read_text()) if RESULTS.is_file() else []
        result["utc"] = time.strftime("%Y-%m-%d %H:%M", time.gmtime())
        atomic_write_text(RESULTS, json.dumps(runs + [result], indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``live`` over a long replay: its memory and its CPU (not a test).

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
last RSS (MB) during the live phase, and the CPU share of one core.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pipeline.live.replay import Replay

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "data_samples" / "paper_compaction_run.mcap"
SAMPLE_SPAN_S = 91.0  # the sample's messages and the second between plays
TICKS = os.sysconf("SC_CLK_TCK")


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
            thread.join()
            proc.wait(timeout=3600)
        passes = sum(1 for ln in log.read_text().splitlines() if " pass " in ln)
    return {"log_h": round(repeat * SAMPLE_SPAN_S / 3600, 3), "speed": speed,
            "rotate_s": rotate_s, "wall_s": round(t1 - t0, 1), "passes_live": passes,
            "rss_peak_mb": round(peak, 1), "rss_last_mb": round(last, 1),
            "cpu_share": round((cpu1 - cpu0) / (t1 - t0), 3), "exit": proc.returncode}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.live")
    p.add_argument("--hours", type=float, default=1.0, help="hours of log to replay")
    p.add_argument("--speed", type=float, default=60.0, help="log seconds per second")
    p.add_argument("--rotate-s", type=float, default=600.0, help="log seconds per file")
    a = p.parse_args(argv)
    print(json.dumps(measure(a.hours, a.speed, a.rotate_s)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The hour side by side: ``analyze``, the notebook-style baseline and the decode floor.

All three run on the same file in the same benchmark run, alternating
(analyze, notebook, floor; then again), each in its own child process under
``/usr/bin/time -v`` for its peak resident memory; the floor's time is the
decode alone, timed inside its child (:func:`benchmarks.floor.decode_to_arrays`),
so that the ratio is the command's whole wall time against the library's
bare decode, as a user would compare them.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

TIME_V = "/usr/bin/time"
_FLOOR_CODE = ("import json, sys, time\n"
               "from benchmarks.floor import decode_to_arrays\n"
               "t = time.perf_counter()\n"
               "decode_to_arrays(sys.argv[1], 'nonseeking')\n"
               "print(json.dumps({'decode_s': time.perf_counter() - t}))\n")


def timed_child(cmd: list[str], cwd: str) -> dict:
    """Wall time (s), peak RSS (MB, ``/usr/bin/time -v``'s maximum resident set) and stdout."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    full = [TIME_V, "-v", *cmd] if shutil.which(TIME_V) else cmd
    t = time.perf_counter()
    p = subprocess.run(full, cwd=cwd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    if p.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(cmd)} exited {p.returncode}: {p.stderr[-2000:]}")
    return {"wall_s": wall, "maxrss_mb": int(m.group(1)) / 1024.0 if m else None,
            "rc": p.returncode, "stdout": p.stdout}


def analyze_cmd(log: str, out_dir: str, workers: int = 1) -> list[str]:
    return [sys.executable, "-m", "pipeline", "analyze", log, "--out", out_dir,
            "--workers", str(workers), "--quiet"]


#: The kinds timed in each round: ``analyze`` in one process, ``analyze`` with
#: the passes on two processes (``--workers 2``), the notebook, the floor.
KINDS = ("analyze", "analyze_w2", "notebook", "floor")


def run(log: str, cwd: str, repeats: int = 3, log_fn=print) -> dict:
    """``repeats`` alternating rounds of the three on ``log`` (relative to ``cwd``).

    Returns
    -------
    dict
        Per kind (``analyze``, ``notebook``, ``floor``): ``times_s``,
        ``median_s``, ``maxrss_mb`` (the largest of the rounds); ``ratios``:
        ``analyze_over_floor``, ``analyze_over_notebook`` (medians) and their
        ranges over the rounds.
    """
    out: dict = {k: {"times_s": [], "maxrss_mb": []} for k in KINDS}
    with tempfile.TemporaryDirectory(prefix="side-") as tmp:
        for i in range(repeats):
            log_fn(f"side by side, round {i + 1} of {repeats}")
            a = timed_child(analyze_cmd(log, os.path.join(tmp, f"out{i}")), cwd)
            a2 = timed_child(analyze_cmd(log, os.path.join(tmp, f"out2w{i}"), 2), cwd)
            n = timed_child([sys.executable, "-m", "benchmarks.notebook", log,
                             os.path.join(tmp, f"notebook{i}.csv")], cwd)
            f = timed_child([sys.executable, "-c", _FLOOR_CODE, log], cwd)
            f_s = json.loads(f["stdout"].strip().splitlines()[-1])["decode_s"]
            for kind, e, s in (("analyze", a, a["wall_s"]), ("analyze_w2", a2, a2["wall_s"]),
                               ("notebook", n, n["wall_s"]), ("floor", f, f_s)):
                out[kind]["times_s"].append(s)
                out[kind]["maxrss_mb"].append(e["maxrss_mb"])
    for v in out.values():
        v["median_s"] = float(np.median(v["times_s"]))
        v["maxrss_mb"] = max((m for m in v["maxrss_mb"] if m is not None), default=None)
    a = np.array(out["analyze"]["times_s"])
    per_floor = a / np.array(out["floor"]["times_s"])
    per_nb = a / np.array(out["notebook"]["times_s"])
    a2 = np.array(out["analyze_w2"]["times_s"])
    out["ratios"] = {
        "analyze_over_floor": out["analyze"]["median_s"] / out["floor"]["median_s"],
        "analyze_over_floor_range": [float(per_floor.min()), float(per_floor.max())],
        "analyze_over_notebook": out["analyze"]["median_s"] / out["notebook"]["median_s"],
        "analyze_over_notebook_range": [float(per_nb.min()), float(per_nb.max())],
        "analyze_w2_over_floor": out["analyze_w2"]["median_s"] / out["floor"]["median_s"],
        "analyze_w2_over_floor_range": _range(a2 / np.array(out["floor"]["times_s"])),
        "analyze_w2_over_notebook": out["analyze_w2"]["median_s"] / out["notebook"]["median_s"],
        "analyze_w2_over_notebook_range": _range(a2 / np.array(out["notebook"]["times_s"])),
    }
    out["commands"] = {
        "analyze": f"python -m pipeline analyze {log} --out OUT --workers 1 --quiet",
        "analyze_w2": f"python -m pipeline analyze {log} --out OUT --workers 2 --quiet",
        "notebook": f"python -m benchmarks.notebook {log} OUT.csv",
        "floor": f"benchmarks.floor.decode_to_arrays({log!r}, 'nonseeking'), timed in its child",
    }
    return out


def _range(x: np.ndarray) -> list[float]:
    return [float(x.min()), float(x.max())]


def map_cost(with_position: str, without: str, cwd: str, repeats: int = 2,
             log_fn=print) -> dict:
    """``analyze`` of a lot log with its position and of the same log without
    it, alternating: the map's share of the run (medians of ``repeats`` rounds)."""
    times: dict = {"with_map": [], "without_map": []}
    with tempfile.TemporaryDirectory(prefix="map-") as tmp:
        for i in range(repeats):
            log_fn(f"map cost, round {i + 1} of {repeats}")
            for kind, log in (("with_map", with_position), ("without_map", without)):
                times[kind].append(timed_child(analyze_cmd(log, os.path.join(tmp, f"{kind}{i}")),
                                               cwd)["wall_s"])
    med = {k: float(np.median(v)) for k, v in times.items()}
    return {"times_s": times, "median_s": med,
            "extra_pct": 100.0 * (med["with_map"] / med["without_map"] - 1.0),
            "commands": [f"python -m pipeline analyze {with_position} --out OUT --workers 1 "
                         "--quiet", f"the same for {without}"]}


def peak_of_analyze(log: str, cwd: str) -> dict:
    """One ``analyze`` of ``log`` under ``/usr/bin/time -v``: wall time and peak RSS."""
    with tempfile.TemporaryDirectory(prefix="peak-") as tmp:
        e = timed_child(analyze_cmd(log, os.path.join(tmp, "out")), cwd)
    e.pop("stdout", None)
    e["command"] = f"/usr/bin/time -v python -m pipeline analyze {log} --out OUT --workers 1 --quiet"
    return e

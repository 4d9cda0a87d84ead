"""Each stage's share of ``analyze``, timed inside the real run.

One in-process ``run_analyze`` call runs with a listener on the chain's
timing hooks (:mod:`pipeline.hooks`): the runner opens a hook around
every declared stage, and the writer around the Rerun recording, the report
and the tables. Nothing is patched, so the chain, its order and its arguments
are exactly those of ``python -m pipeline analyze``. Stages nest (the
spectrograms inside the readings' pool, the Rerun recording and the report
inside the tables): each is charged its own time, without the stages inside
it. The arguments of every chain stage's calls are kept so that the slowest
stage can be run again under cProfile, alone.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import resource
import sys
import time
from collections import defaultdict
from collections.abc import Callable

from pipeline import hooks

#: The benchmark's group of every hooked stage (chain stages by their
#: declared names, the outputs by the writer's).
STAGE_GROUPS = {
    "read": "ingest",
    "passes": "segment", "quality": "segment",
    "readings": "tracking", "pickup_lag": "tracking", "excitation": "tracking",
    "orders": "orders", "chassis": "orders",
    "curves": "spectral", "peaks": "spectral", "indicators": "spectral",
    "spectrogram": "spectrogram", "spectrograms": "spectrogram",
    "fit": "fit", "track_basis": "fit", "compaction": "fit", "amplitude_dependence": "fit",
    "lot_map": "map",
    "viewer_traces": "viewer data", "view": "viewer data",
    "rerun": "Rerun", "report_section": "report",
    "tables": "tables",
}
STAGES = ("ingest", "segment", "tracking", "orders", "spectral", "spectrogram", "fit", "map",
          "viewer data", "Rerun", "report", "tables")


class _Timers:
    """A listener on the stage hooks: wall and CPU seconds, calls and peak
    memory rise per group, each stage without the stages inside it."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.cpu_s: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.saved: dict[str, list[tuple[Callable, tuple, dict]]] = defaultdict(list)
        self.peak_rise_mb: dict[str, float] = defaultdict(float)
        self.keep_args = True
        self._open: list[list] = []  # [group, peak at start, wall of inner stages, cpu of inner]

    def __call__(self, event: hooks.StageEvent) -> None:
        group = STAGE_GROUPS.get(event.name, event.name)
        if event.phase == "start":
            self._open.append([group, _peak_mb(), 0.0, 0.0])
            if self.keep_args and event.fn is not None:
                self.saved[group].append((event.fn, (), dict(event.kwargs or {})))
            return
        group, peak0, inner_wall, inner_cpu = self._open.pop()
        self.seconds[group] += event.wall_s - inner_wall
        self.cpu_s[group] += event.cpu_s - inner_cpu
        self.calls[group] += 1
        if not self._open:  # the outermost stage's rise (an inner one's is in it)
            self.peak_rise_mb[group] += _peak_mb() - peak0
        else:
            self._open[-1][2] += event.wall_s
            self._open[-1][3] += event.cpu_s


def _peak_mb() -> float:
    """This process's peak resident memory so far (MB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def staged_run(path: str, out_dir: str, keep_args: bool = True) -> dict:
    """Run ``analyze path --out out_dir`` in this process with stage timers.

    Returns
    -------
    dict
        ``total_s`` (the ``run_analyze`` call) and ``total_cpu_s``,
        ``stages_s`` (wall), ``stages_cpu_s`` (this process's CPU time: what a
        busy shared machine does not inflate), ``calls`` and
        ``peak_rise_mb`` (how much the process's peak memory rose during the
        stage) per stage, ``other_s`` (what no stage accounts for: hashing,
        result assembly), ``peak_mb``, and a private ``_timers`` for
        :func:`profile_stage` (its calls' arguments kept if ``keep_args``).
    """
    from pipeline.batch import run_analyze

    timers = _Timers()
    timers.keep_args = keep_args
    args = argparse.Namespace(paths=[path], out=out_dir, machine=None, workers=1,
                              scheduler=None, quiet=True, resume=False)
    with hooks.listening(timers):
        t, c = time.perf_counter(), time.process_time()
        rc = run_analyze(args)
        total, total_cpu = time.perf_counter() - t, time.process_time() - c
    stages = {s: timers.seconds.get(s, 0.0) for s in STAGES}
    return {"rc": rc, "total_s": total, "total_cpu_s": total_cpu, "stages_s": stages,
            "stages_cpu_s": {s: timers.cpu_s.get(s, 0.0) for s in STAGES},
            "calls": {s: timers.calls.get(s, 0) for s in STAGES},
            "peak_rise_mb": {s: timers.peak_rise_mb.get(s, 0.0) for s in STAGES},
            "peak_mb": _peak_mb(), "other_s": total - sum(stages.values()), "_timers": timers}


def profile_stage(timers: _Timers, stage: str, top: int = 15,
                  budget_s: float = 15.0) -> dict:
    """Run one stage's recorded calls again under cProfile.

    Only the first calls whose timed cost adds up to about ``budget_s`` are
    profiled (all of them for a cheap stage), to keep the benchmark short.

    Returns
    -------
    dict
        ``stage``, ``seconds`` (under the profiler), ``top_tottime`` and
        ``top_cumtime``: rows of (function, calls, tottime_s, cumtime_s).
    """
    recorded = timers.saved.get(stage, [])
    per_call = timers.seconds.get(stage, 0.0) / max(1, len(recorded))
    n = len(recorded) if per_call <= 0 else max(1, min(len(recorded), int(budget_s / per_call)))
    calls = recorded[:n]
    prof = cProfile.Profile()
    t = time.perf_counter()
    prof.enable()
    for fn, args, kwargs in calls:
        fn(*args, **kwargs)
    prof.disable()
    seconds = time.perf_counter() - t
    stats = pstats.Stats(prof, stream=io.StringIO())

    def rows(key: str) -> list[list]:
        stats.sort_stats(key)
        out = []
        for func in stats.fcn_list[:top]:  # type: ignore[attr-defined]
            cc, nc, tt, ct, _ = stats.stats[func]  # type: ignore[attr-defined]
            filename, line, name = func
            where = _short(filename)
            out.append([f"{where}:{line}({name})" if line else name, nc, tt, ct])
        return out

    return {"stage": stage, "calls": len(calls), "calls_recorded": len(recorded),
            "seconds_profiled": seconds,
            "top_tottime": rows("tottime"), "top_cumtime": rows("cumulative")}


def _short(filename: str) -> str:
    """A profile row's file, relative to the package or the site-packages folder."""
    for marker in ("site-packages/", "/pipeline/", "/benchmarks/"):
        if marker in filename:
            tail = filename.split(marker, 1)[1]
            return tail if marker == "site-packages/" else marker.strip("/") + "/" + tail
    return filename


if __name__ == "__main__":
    # python -m benchmarks.stages PATH OUT RESULT_JSON: one staged run, its figures as JSON
    res = staged_run(sys.argv[1], sys.argv[2], keep_args=False)
    res.pop("_timers")
    with open(sys.argv[3], "w", encoding="utf-8") as fh:
        json.dump(res, fh)

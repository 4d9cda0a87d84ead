"""Each stage's share of ``analyze``, timed inside the real run.

The stage functions ``pipeline.batch`` calls are wrapped with timers for the
length of one in-process ``run_analyze`` call, so the chain, its order and its
arguments are exactly those of ``python -m pipeline analyze``. A stage called
from inside another timed stage counts for the outer one only. The arguments
of every call are kept so that the slowest stage can be run again under
cProfile, alone.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import io
import json
import pstats
import resource
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterator

#: (stage, module, attribute) of every timed function.
STAGE_FUNCTIONS = (
    ("ingest", "pipeline.io", "read"),
    ("segment", "pipeline.segment", "split_passes"),
    ("segment", "pipeline.segment", "pass_quality"),
    ("tracking", "pipeline.tracking", "pass_readings"),
    ("tracking", "pipeline.tracking", "file_lag"),
    ("tracking", "pipeline.tracking", "track_pass"),
    ("orders", "pipeline.tracking", "order_amplitudes"),
    ("orders", "pipeline.tracking", "chassis_motion"),
    ("spectral", "pipeline.spectral", "response_curves"),
    ("spectral", "pipeline.spectral", "find_peaks"),
    ("spectral", "pipeline.spectral", "indicators"),
    ("spectrogram", "pipeline.spectral", "spectrogram"),
    ("fit", "pipeline.fit", "fit_pass"),
    ("fit", "pipeline.fit", "compaction_curve"),
    ("viewer data", "pipeline.outputs.viewer_data", "channel_trace"),
    ("viewer data", "pipeline.outputs.viewer_data", "speed_trace"),
    ("Rerun", "pipeline.outputs.rerun.log", "write_rrd"),
    ("report", "pipeline.outputs.writer", "write_section"),  # the input's report section
    ("tables", "pipeline.outputs.writer", "finish_input"),
    ("tables", "pipeline.outputs.writer", "finish_run"),  # tables, summary, report
)
STAGES = ("ingest", "segment", "tracking", "orders", "spectral", "spectrogram", "fit",
          "viewer data", "Rerun", "report", "tables")
#: Stages timed inside ``tables`` (``finish_input``) and charged to themselves.
NESTED_IN_TABLES = ("Rerun", "report")


class _Timers:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.cpu_s: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.saved: dict[str, list[tuple[Callable, tuple, dict]]] = defaultdict(list)
        self.peak_rise_mb: dict[str, float] = defaultdict(float)
        self.active: str | None = None
        self.keep_args = True

    def wrap(self, stage: str, fn: Callable) -> Callable:
        def timed(*args, **kwargs):
            if self.active is not None:
                if self.active == "tables" and stage in NESTED_IN_TABLES:
                    # write_rrd and the report section run inside finish_input:
                    # charge them to themselves, not to tables
                    t, c = time.perf_counter(), time.process_time()
                    try:
                        return fn(*args, **kwargs)
                    finally:
                        dt = time.perf_counter() - t
                        dc = time.process_time() - c
                        self.seconds[stage] += dt
                        self.seconds["tables"] -= dt
                        self.cpu_s[stage] += dc
                        self.cpu_s["tables"] -= dc
                        self.calls[stage] += 1
                        if self.keep_args:
                            self.saved[stage].append((fn, args, kwargs))
                return fn(*args, **kwargs)
            self.active = stage
            peak0 = _peak_mb()
            t, c = time.perf_counter(), time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[stage] += time.perf_counter() - t
                self.cpu_s[stage] += time.process_time() - c
                self.peak_rise_mb[stage] += _peak_mb() - peak0
                self.calls[stage] += 1
                self.active = None
                if self.keep_args and stage not in ("tables", "Rerun"):
                    self.saved[stage].append((fn, args, kwargs))
        return timed


def _peak_mb() -> float:
    """This process's peak resident memory so far (MB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


@contextlib.contextmanager
def _patched(timers: _Timers) -> Iterator[None]:
    import importlib

    undo = []
    try:
        for stage, mod_name, attr in STAGE_FUNCTIONS:
            mod = importlib.import_module(mod_name)
            orig = getattr(mod, attr)
            setattr(mod, attr, timers.wrap(stage, orig))
            undo.append((mod, attr, orig))
        yield
    finally:
        for mod, attr, orig in reversed(undo):
            setattr(mod, attr, orig)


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
    with _patched(timers):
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

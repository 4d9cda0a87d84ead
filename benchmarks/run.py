"""``python -m benchmarks.run`` (``make bench``): throughput, memory and scale-out of ``analyze``.

Generates the inputs once (:mod:`benchmarks.inputs`), then measures

0. side by side on the protobuf hour, alternating: the ``analyze`` command,
   the notebook-style baseline (:mod:`benchmarks.notebook`) and the ``mcap``
   library's decode (:mod:`benchmarks.sidebyside`); the start-up to the first
   byte read (:mod:`benchmarks.startup`);
1. end to end: the ``analyze`` command on the JSON hour and the CSV export,
   each in a child process (wall time, peak resident memory);
2. stage shares: one in-process ``run_analyze`` of the protobuf hour with the
   stage functions timed (:mod:`benchmarks.stages`), and the slowest stage
   again under cProfile;
3. the decode floor with the ``mcap`` library (:mod:`benchmarks.floor`);
4. the protobuf fast path against the generic reader (:mod:`benchmarks.fastpath`);
5. memory: reading the hour and the ten hours in child processes; with
   ``--full``, the whole ``analyze`` of the ten hours and of a 24-hour log
   under ``/usr/bin/time -v`` (ten and 24 times the hour's time, beyond the
   default run's ten-minute budget; the default run reports the last
   ``--full`` figures, with their date);
6. the sample logs' folder with ``--workers 1`` and ``--workers 2``.

and writes ``benchmarks/results.json`` and ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import fastpath, floor, inputs, machine, report, sidebyside, stages, startup

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent
SAMPLES = "data_samples"
WHAT = {
    "hour_json": "1 h, JSON, zstd chunks",
    "hour_protobuf": "1 h, protobuf, zstd chunks",
    "hour_csv": "CSV export of the same hour (+ machine file)",
    "ten_hours_protobuf": "10 h, protobuf, the hour repeated ten times",
    "day_protobuf": "24 h, protobuf, the hour repeated 24 times (`--full` only)",
}


def _log(msg: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def _rel(p: Path | str) -> str:
    p = Path(p)
    try:
        return str(p.resolve().relative_to(ROOT))
    except ValueError:
        return p.name


def _child(cmd: list[str], shown: str) -> dict:
    """Run ``cmd`` (from the project folder) in a child; wall time and peak RSS."""
    out = subprocess.run([sys.executable, "-m", "benchmarks.child", "--", *cmd], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    if res["rc"] not in (0, 1):
        raise RuntimeError(f"{shown} exited {res['rc']}: {res['stderr_tail']}")
    return {"wall_s": res["wall_s"], "maxrss_mb": res["maxrss_mb"], "rc": res["rc"],
            "command": shown, "load": machine.load_average()}


def _analyze_cmd(path: Path, out_dir: str, workers: int = 1) -> tuple[list[str], str]:
    args = ["-m", "pipeline", "analyze", _rel(path), "--out", out_dir, "--quiet"]
    shown = f"python -m pipeline analyze {_rel(path)} --out OUT --quiet"
    if workers != 1:
        args += ["--workers", str(workers)]
        shown += f" --workers {workers}"
    return [sys.executable, *args], shown


def _read_cmd(path: Path) -> tuple[list[str], str]:
    code = f"from pipeline.io import read; read({_rel(path)!r})"
    return [sys.executable, "-c", code], f'python -c "{code}"'


def _array_mb(n_samples_per_channel: int, n_channels: int, n_speed: int) -> float:
    """The recording's own arrays: float32 values + uint8 flags, float64 speed t and rpm."""
    return (n_channels * n_samples_per_channel * 5 + n_speed * 16) / 2**20


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.run", description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true",
                    help="also run analyze on the 10-hour and 24-hour logs (34x the hour's time)")
    ap.add_argument("--repeats", type=int, default=3, help="repetitions of the cheap timings")
    ap.add_argument("--out", metavar="DIR", default=None,
                    help="write RESULTS.md and results.json here (default: benchmarks/)")
    ap.add_argument("--smoke", metavar="DIR", default=None,
                    help="check this script quickly: the sample logs stand in for the inputs "
                         "and the results go to DIR")
    args = ap.parse_args(argv)
    t_bench = time.perf_counter()
    os.chdir(ROOT)
    desc = machine.describe()
    _log(f"machine: {desc['nproc']} CPUs, {desc['cpu_model']}, load {desc['load_average_start']}")
    if args.smoke:
        d = ROOT / SAMPLES
        paths = {"hour_json": d / "paper_compaction_run.mcap",
                 "hour_protobuf": d / "heavy_roller.mcap", "hour_csv": d / "csv_export.csv",
                 "ten_hours_protobuf": d / "heavy_roller.mcap"}
    else:
        paths = inputs.ensure_inputs(log=_log, day=args.full)
    results: dict = {"machine": desc, "commands": [], "bounds": [],
                     "invocation": " ".join(["python -m benchmarks.run", *(argv if argv is not None
                                                                            else sys.argv[1:])])}
    from pipeline import __version__
    results["pipeline_version"] = __version__

    # durations and sizes from one read of the hour (the arrays the recording holds)
    from pipeline.io import read
    rec = read(paths["hour_protobuf"])
    hour_s = float(rec.t_end_s)
    n_ch = len(rec.channels)
    n_samp = max(len(c) for c in rec.channels.values())
    n_speed = 0 if rec.speed is None else int(rec.speed.t_s.size)
    del rec
    dur = {"hour_json": hour_s, "hour_protobuf": hour_s, "hour_csv": hour_s,
           "ten_hours_protobuf": (1 if args.smoke else inputs.REPEATS_10H) * hour_s,
           "day_protobuf": inputs.REPEATS_24H * hour_s}
    results["inputs"] = {k: {"file": _rel(p), "size_mb": p.stat().st_size / 1e6,
                             "duration_s": dur[k], "what": WHAT[k]} for k, p in paths.items()}
    results["inputs_note"] = (
        f"Simulated with `pipeline.simulate.simulate_run` (paper machine with c2 = c3 = 1e4 N s/m, "
        f"{inputs.N_PASSES} passes of {sum(inputs.PASS_TIMING.values()):g} s, k1 from 1e7 to 6e7 N/m, omega_op "
        f"{inputs.OMEGA_OP_RAD_S:g} rad/s, 3 accelerometers at 1 kHz, speed at "
        f"{inputs.SPEED_RATE_HZ:g} Hz, seed {inputs.SEED}) and written with "
        "`pipeline.io.mcap.writer.write_mcap` (100-sample blocks) and "
        "`pipeline.io.csv.writer.write_csv`. The 10-hour log is the simulated hour repeated "
        "ten times end to end (samples, speed and pass markers shifted by the hour's length, "
        "blocks renumbered by the writer), not ten simulated hours. Inputs are cached in "
        "`benchmarks/inputs/` (git-ignored) and regenerated only when missing.")

    with tempfile.TemporaryDirectory(prefix="bench-") as tmp:
        # 0. the hour side by side with the notebook and the decode floor; start-up
        hour = _rel(paths["hour_protobuf"])
        side = sidebyside.run(hour, str(ROOT), args.repeats, _log)
        side["load"] = machine.load_average()
        results["side_by_side"] = side
        results["commands"] += list(side["commands"].values())
        _log("start-up to the first byte read")
        ups = [startup.first_read(hour, os.path.join(tmp, f"startup{i}")) for i in range(2)]
        best = min(ups, key=lambda u: u["first_read_s"])
        results["startup_first_read"] = {**best, "times_s": [u["first_read_s"] for u in ups],
                                         "median_s": float(np.median([u["first_read_s"]
                                                                      for u in ups]))}
        results["commands"].append(f"python -X importtime -m pipeline analyze {hour} --out OUT "
                                   "--quiet, with an audit hook noting the log's first open "
                                   "(benchmarks/startup.py)")

        # 1. end to end, child processes (the protobuf hour: the side-by-side rounds)
        e2e = {"hour_protobuf": {"wall_s": side["analyze"]["median_s"],
                                 "maxrss_mb": side["analyze"]["maxrss_mb"], "rc": 0,
                                 "command": side["commands"]["analyze"], "load": side["load"],
                                 "rtf": dur["hour_protobuf"] / side["analyze"]["median_s"]}}
        for key in ("hour_json", "hour_csv"):
            cmd, shown = _analyze_cmd(paths[key], os.path.join(tmp, f"e2e-{key}"))
            _log(f"end to end: {shown}")
            e = _child(cmd, shown)
            e["rtf"] = dur[key] / e["wall_s"]
            e2e[key] = e
            results["commands"].append(shown)
        startup_cmd = [sys.executable, "-c", "import pipeline.batch, pipeline.outputs.writer, "
                       "pipeline.outputs.rerun.log, pipeline.fit, pipeline.tracking, "
                       "pipeline.spectral, pandas, pyarrow"]
        import_s = [_child(startup_cmd, "imports")["wall_s"] for _ in range(2)]
        results["end_to_end"] = e2e
        results["startup_s"] = float(np.median(import_s))

        # 2. stage shares in process
        _log("stage shares (in process)")
        staged = stages.staged_run(_rel(paths["hour_protobuf"]), os.path.join(tmp, "staged"))
        timers = staged.pop("_timers")
        staged["rtf"] = hour_s / staged["total_s"]
        staged["load"] = machine.load_average()
        # the slowest of the chain's stages (the writer's hooks keep no calls to run again)
        kept = {s: t for s, t in staged["stages_s"].items() if timers.saved.get(s)}
        slowest = max(kept or staged["stages_s"], key=(kept or staged["stages_s"]).get)
        _log(f"profiling the slowest stage: {slowest}")
        staged["profile"] = stages.profile_stage(timers, slowest)
        del timers
        results["stages"] = staged
        results["commands"].append("in process: pipeline.batch.run_analyze(paths=["
                                   f"'{_rel(paths['hour_protobuf'])}'], workers=1) with the "
                                   "stages timed through the chain's hooks (benchmarks/stages.py)")

        # 3. decode floor
        fl = {}
        for key in ("hour_protobuf", "hour_json"):
            _log(f"decode floor: {key}")
            f = floor.time_floor(_rel(paths[key]), 1)
            f["load"] = machine.load_average()
            fl[key] = f
        results["floor"] = fl
        results["commands"].append("floor: benchmarks.floor.decode_to_arrays(path, reader), "
                                   "1 run each reader, in the benchmark's own process")

        # 4. fast path
        _log("protobuf fast path")
        fpth = fastpath.measure(_rel(paths["hour_protobuf"]), args.repeats)
        fpth["load"] = machine.load_average()
        results["fast_path"] = fpth
        f_pb = side["floor"]["median_s"]  # the floor measured alternating with analyze
        read_s = fpth.get("fast_read_s")  # the pipeline's reader as it runs
        results["ratios"] = {
            "end_to_end_over_floor": e2e["hour_protobuf"]["wall_s"] / f_pb,
            "in_process_over_floor": staged["total_s"] / f_pb,
            "read_over_floor": None if read_s is None else read_s / f_pb,
            "json_end_to_end_over_floor": e2e["hour_json"]["wall_s"] / fl["hour_json"]["floor_s"],
        }

        # 5. memory
        mem: dict = {}
        for key, label in (("hour_protobuf", "hour_read"), ("ten_hours_protobuf", "ten_hours_read")):
            cmd, shown = _read_cmd(paths[key])
            _log(f"memory: {shown}")
            e = _child(cmd, shown)
            e["what"] = f"reading `{_rel(paths[key])}` (`pipeline.io.read`)"
            mem[label] = e
            results["commands"].append(shown)
        arrays_1h = _array_mb(n_samp, n_ch, n_speed)
        arrays_10h = inputs.REPEATS_10H * arrays_1h
        mem["recording_arrays_mb"] = {"hour": arrays_1h, "ten_hours": arrays_10h}
        if args.full:
            for key, label in (("ten_hours_protobuf", "ten_hours_peak"),
                               ("day_protobuf", "day_peak")):
                _log(f"memory: analyze {_rel(paths[key])} under /usr/bin/time -v")
                e = sidebyside.peak_of_analyze(_rel(paths[key]), str(ROOT))
                e["rtf"] = dur[key] / e["wall_s"]
                e["measured_utc"] = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
                mem[label] = e
                results["commands"].append(e["command"])
        else:
            mem.update(_carried_peaks(args.out))
        ten = mem.get("ten_hours_peak")
        if ten and ten.get("maxrss_mb") and e2e["hour_protobuf"]["maxrss_mb"]:
            g_peak = ten["maxrss_mb"] - e2e["hour_protobuf"]["maxrss_mb"]
            what = "`analyze`, 10 h against 1 h" + (" (10 h carried from the last `--full` run)"
                                                    if ten.get("carried") else "")
        else:
            g_peak = mem["ten_hours_read"]["maxrss_mb"] - mem["hour_read"]["maxrss_mb"]
            what = "reading alone; `analyze` of 10 h runs with `--full`"
        mem["growth"] = {"peak_growth_mb": g_peak, "array_growth_mb": arrays_10h - arrays_1h,
                         "ratio": g_peak / (arrays_10h - arrays_1h), "what": what}
        mem["note"] = (
            f"The recording's own arrays (float32 samples and uint8 flags of {n_ch} channels, "
            f"float64 speed times and rpm): {arrays_1h:.0f} MB for the hour, {arrays_10h:.0f} MB "
            f"for ten hours. Peak RSS of `analyze` on the protobuf hour: "
            f"{e2e['hour_protobuf']['maxrss_mb']:.0f} MB; JSON hour "
            f"{e2e['hour_json']['maxrss_mb']:.0f} MB; CSV export {e2e['hour_csv']['maxrss_mb']:.0f} MB."
            + ("" if args.full else " The 10-hour and 24-hour `analyze` runs (ten and 24 times "
               "the hour's wall time) are left to `python -m benchmarks.run --full` to keep "
               "`make bench` within ten minutes; their figures here are that run's, dated."))
        results["memory"] = mem

        # 6. local scale-out over the sample logs
        runs = []
        tables = []
        n_files = len([p for p in (ROOT / SAMPLES).iterdir() if p.suffix in (".mcap", ".csv")])
        for workers in (1, 2):
            out_dir = os.path.join(tmp, f"workers{workers}")
            cmd, shown = _analyze_cmd(ROOT / SAMPLES, out_dir, workers)
            _log(f"scale-out: {shown}")
            e = _child(cmd, shown)
            e["workers"] = workers
            runs.append(e)
            results["commands"].append(shown)
            p = Path(out_dir) / "passes.csv"
            tables.append(p.read_bytes() if p.exists() else None)
        results["workers"] = {"folder": SAMPLES, "n_files": n_files, "runs": runs,
                              "identical_tables": tables[0] is not None and tables[0] == tables[1]}

        # 7. the map's cost: a lot hour with position against the same log without
        if not args.smoke:
            lot = inputs.ensure_lot_inputs(log=_log)
            mc = sidebyside.map_cost(_rel(lot["lot_hour"]), _rel(lot["lot_hour_no_position"]),
                                     str(ROOT), 2, _log)
            mc["load"] = machine.load_average()
            mc["what"] = (f"The lot: {inputs.LOT_LANES} lanes of 50 m, "
                          f"{inputs.LOT_PASSES_PER_LANE} passes each, RTK fixes at 10 Hz, "
                          "simulated by `pipeline.simulate.lot_run.simulate_lot` (seed "
                          f"{inputs.LOT_SEED}); the log without position is the same recording "
                          "written without its fixes.")
            mc["files"] = {k: {"file": _rel(p), "size_mb": p.stat().st_size / 1e6}
                           for k, p in lot.items()}
            results["map_cost"] = mc
            results["commands"] += mc["commands"]

    results["bounds"] = _bounds(results, hour_s)
    long_runs = [results["memory"].get(k) for k in ("ten_hours_peak", "day_peak")]
    results["default_run_s_estimate"] = (time.perf_counter() - t_bench
                                         - sum(e["wall_s"] for e in long_runs
                                               if e and not e.get("carried")))
    results["load_average_end"] = machine.load_average()
    results["bench_wall_s"] = time.perf_counter() - t_bench
    results["finished_utc"] = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    dest = Path(args.smoke or args.out or HERE)
    season = HERE / "season.json"  # `make bench-season`'s last figures, carried
    if season.exists():
        results["season"] = json.loads(season.read_text(encoding="utf-8"))
    report.write(results, dest)
    _log(f"wrote {_rel(dest / 'RESULTS.md')} in {results['bench_wall_s']:.0f} s")
    return 0


def _carried_peaks(out: str | None) -> dict:
    """The last measured 10-hour and 24-hour peaks: ``results.json`` of the last
    ``--full`` run, or ``peaks.json`` (``python -m benchmarks.peaks``), the newer."""
    got: dict = {}
    for name, sub in (("results.json", "memory"), ("peaks.json", None)):
        try:
            doc = json.loads((Path(out or HERE) / name).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        mem = doc.get(sub, {}) if sub else doc
        for k in ("ten_hours_peak", "day_peak"):
            if k in mem and mem[k].get("measured_utc", "") >= got.get(k, {}).get("measured_utc", ""):
                got[k] = {**mem[k], "carried": True}
    return got


#: Why a stage's peak rises with the log's length (as of this code; checked by reading it).
WHY_MEMORY = {
    "ingest": "Reading holds the decoded blocks (float32 chunks, freed as they are copied) "
              "and the assembled channels (values and flags) while it assembles them.",
    "segment": "Segmenting takes whole-channel validity masks (one byte per sample, made "
               "afresh by each `Channel.valid`) for the drum energy and the pass quality.",
    "tracking": "The tracker holds every pass's drum frequency readings until the pickup lag, "
                "estimated from all passes at once, is known.",
}


def _bounds(r: dict, hour_s: float) -> list[str]:
    """What limits each missed goal, in words, from the figures."""
    out = []
    budget = hour_s / report.GOAL_RTF
    st = r["stages"]
    total = st["total_s"]
    ranked = sorted(st["stages_s"].items(), key=lambda kv: -kv[1])
    top = ", ".join(f"{k} {v:.1f} s ({100 * v / total:.0f} %)" for k, v in ranked[:4])
    out.append(f"The 1500x goal leaves {budget:.2f} s for the hour. In process the run takes "
               f"{total:.1f} s; the largest stages: {top}.")
    prof = st.get("profile") or {}
    if prof.get("top_tottime"):
        fns = "; ".join(f"`{fn}` {tt:.2f} s own" for fn, _, tt, _ in prof["top_tottime"][:5])
        out.append(f"Inside the slowest stage ({prof['stage']}), most own time goes to: {fns}.")
    f_pb = r["side_by_side"]["floor"]["median_s"]
    verdict = ("so on this machine the 1500x goal is below the library's decode floor"
               if f_pb > budget else "within the 1500x budget")
    out.append(f"The `mcap` library alone needs {f_pb:.2f} s to decode the protobuf hour into "
               f"arrays ({hour_s / f_pb:.0f}x real time), {verdict}; the pipeline's own reader "
               f"(`pipeline.io.read`) takes {r['fast_path'].get('fast_read_s', float('nan')):.2f} s"
               + (f" ({r['fast_path']['generic_read_s']:.2f} s without its fast path)"
                  if r["fast_path"].get("applied") else "") + ".")
    out.append(f"Starting Python and importing the pipeline's dependencies (Rerun, pandas, "
               f"pyarrow, scipy) costs {r['startup_s']:.2f} s of every `analyze` command.")
    ra = r["ratios"]
    if ra.get("read_over_floor") is not None:
        out.append(f"Against the floor: reading alone is {ra['read_over_floor']:.2f}x the floor; "
                   f"the analysis stages after it make the whole run "
                   f"{ra['in_process_over_floor']:.0f}x the floor in process.")
    mem = r["memory"]
    ten = mem.get("ten_hours_analyze") or {}
    if ten.get("stages"):
        rises = sorted(ten["stages"]["peak_rise_mb"].items(), key=lambda kv: -kv[1])
        top = ", ".join(f"{k} +{v:.0f} MB" for k, v in rises[:3] if v > 0)
        out.append(f"Memory of the 10-hour `analyze` peaks at {ten['maxrss_mb']:.0f} MB against "
                   f"{mem['recording_arrays_mb']['ten_hours']:.0f} MB of recording arrays; the "
                   f"peak rises most during: {top}. "
                   + " ".join(WHY_MEMORY[k] for k, v in rises[:3] if v > 0 and k in WHY_MEMORY)
                   + " Reading alone peaks at "
                   f"{mem['ten_hours_read']['maxrss_mb']:.0f} MB.")
    return out


if __name__ == "__main__":
    sys.exit(main())

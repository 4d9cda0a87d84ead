"""``benchmarks/RESULTS.md`` from the results dict (written atomically with the JSON)."""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.io.atomic import atomic_open

GOAL_RTF = 1500.0
GOAL_E2E_OVER_FLOOR = 4.0
GOAL_OVER_NOTEBOOK = 1.5
GOAL_STARTUP_S = 0.6
GOAL_10H_OVER_1H = 2.0
GOAL_DAY_MB = 4096.0
STAGE_LABELS = {"ingest": "ingest (`pipeline.io.read`)", "Rerun": "Rerun (`.rrd`)",
                "report": "report section (`write_section`: figures)",
                "tables": "tables (CSV, Parquet), summary, report page",
                "viewer data": "viewer data (traces)"}


def _f(v, fmt: str = ".2f", none: str = "n/a") -> str:
    return none if v is None else format(v, fmt)


def _met(ok: bool | None) -> str:
    return "not measured" if ok is None else ("yes" if ok else "no")


def _peak_text(e: dict | None) -> str:
    if not e or e.get("maxrss_mb") is None:
        return "not measured (`python -m benchmarks.run --full`)"
    when = (f", measured apart at {e.get('measured_utc', '?')} (`--full` or `benchmarks.peaks`)"
            if e.get("carried") else "")
    return f"{e['maxrss_mb']:.0f} MB ({e['wall_s']:.0f} s{when})"


def _speed_rows(a: dict, nb: dict, fl: dict, ra: dict, key: str, how: str) -> list[str]:
    """The two speed goals for one way of running ``analyze``."""
    fo = ra.get(f"{key}_over_floor")
    rng = ra.get(f"{key}_over_floor_range") or [None, None]
    rows = [f"| end to end by command <= {GOAL_E2E_OVER_FLOOR:g}x the `mcap` library's "
            f"decode of the same file, same run; {how} | {_f(fo)}x: `analyze` "
            f"{_f(a.get('median_s'))} s, decode {_f(fl.get('median_s'))} s (medians of "
            f"{len(a.get('times_s', []))} alternating rounds; per round {_f(rng[0])}-"
            f"{_f(rng[1])}x) | {_met(None if fo is None else fo <= GOAL_E2E_OVER_FLOOR)} |"]
    on = ra.get(f"{key}_over_notebook")
    rng = ra.get(f"{key}_over_notebook_range") or [None, None]
    speedup = None if not on else 1.0 / on
    rows.append(f"| at least {GOAL_OVER_NOTEBOOK:g}x faster than the notebook-style baseline "
                f"(one process), same file, same run; {how} | {_f(speedup)}x (`analyze` "
                f"{_f(a.get('median_s'))} s, notebook {_f(nb.get('median_s'))} s; `analyze` "
                f"takes {_f(on)}x the notebook's time, per round {_f(rng[0])}-{_f(rng[1])}x) | "
                f"{_met(None if speedup is None else speedup >= GOAL_OVER_NOTEBOOK)} |")
    return rows


def _map_cost(r: dict) -> list[str]:
    mc = r.get("map_cost")
    if not mc:
        return []
    t, med = mc["times_s"], mc["median_s"]
    files = mc.get("files", {})
    return ["", "## The map's cost (an hour on a lot)", "",
            "| log | times (s) | median (s) |", "|---|---|---|",
            f"| `{files.get('lot_hour', {}).get('file', 'lot_hour')}` (with GNSS position) | "
            f"{', '.join(f'{x:.2f}' for x in t['with_map'])} | {med['with_map']:.2f} |",
            f"| `{files.get('lot_hour_no_position', {}).get('file', '')}` (the same log without "
            f"it) | {', '.join(f'{x:.2f}' for x in t['without_map'])} | "
            f"{med['without_map']:.2f} |", "",
            f"The map (drum track, footprint, cells, statistics, its report figures, Rerun "
            f"views and files) adds {mc['extra_pct']:.1f} % to the run (`--workers 1`, "
            f"alternating rounds; load {mc.get('load')}). {mc.get('what', '')}"]


def _goal_rows(r: dict) -> list[str]:
    """The issue's goals, each against its figure from this run (or the last ``--full``)."""
    side = r.get("side_by_side", {})
    a, nb, fl = side.get("analyze", {}), side.get("notebook", {}), side.get("floor", {})
    ra = side.get("ratios", {})
    up = r.get("startup_first_read", {})
    mem = r.get("memory", {})
    hour_s = r.get("inputs", {}).get("hour_protobuf", {}).get("duration_s")
    rows = ["| goal | measured | met |", "|---|---|---|"]
    for key, how in (("analyze", "one process (`--workers 1`)"),
                     ("analyze_w2", "the passes on two processes (`--workers 2`)")):
        if key not in side:
            continue
        rows += _speed_rows(side[key], nb, fl, ra, key, how)
    fr = up.get("first_read_s")
    top = ", ".join(f"`{m}` {s:.2f} s" for m, s in up.get("top_imports", [])[:3])
    rows.append(f"| start-up <= {GOAL_STARTUP_S:g} s from the command to the first byte read | "
                f"{_f(fr)} s (best of {len(up.get('times_s', []))}; imports before it "
                f"{_f(up.get('imports_before_s'))} s, the largest: {top}) | "
                f"{_met(None if fr is None else fr <= GOAL_STARTUP_S)} |")
    p1 = a.get("maxrss_mb")
    ten, day = mem.get("ten_hours_peak"), mem.get("day_peak")
    ratio = ten["maxrss_mb"] / p1 if ten and p1 and ten.get("maxrss_mb") else None
    rows.append(f"| memory: 10 h peak <= {GOAL_10H_OVER_1H:g}x the 1 h peak "
                f"(`/usr/bin/time -v`) | 1 h {_f(p1, '.0f')} MB; 10 h {_peak_text(ten)}; "
                f"ratio {_f(ratio)} | {_met(None if ratio is None else ratio <= GOAL_10H_OVER_1H)} |")
    dp = day.get("maxrss_mb") if day else None
    rows.append(f"| memory: a 24 h log (by repetition) within {GOAL_DAY_MB / 1024:g} GB | "
                f"{_peak_text(day)} | {_met(None if dp is None else dp <= GOAL_DAY_MB)} |")
    rtf = None if not (hour_s and a.get("median_s")) else hour_s / a["median_s"]
    rows.append(f"| moonshot: {GOAL_RTF:.0f}x real time by command | {_f(rtf, '.0f')}x "
                f"({_f(a.get('median_s'))} s for the hour) | "
                f"{_met(None if rtf is None else rtf >= GOAL_RTF)} |")
    return rows


def render(r: dict) -> str:
    m = r["machine"]
    lines = ["# Benchmark results", "",
             f"Written by `{r.get('invocation', 'python -m benchmarks.run')}` "
             f"(`make bench` runs it without `--full`) at {r['finished_utc']}, "
             f"in {r['bench_wall_s']:.0f} s (without `--full`'s 10-hour and 24-hour `analyze`: about "
             f"{r['default_run_s_estimate']:.0f} s); pipeline {r.get('pipeline_version', '')}.",
             "Raw numbers: `benchmarks/results.json`. Timings are wall-clock seconds on a "
             "machine shared with other work; the load average is recorded with each figure.", "",
             "## Machine", "",
             f"- {m['nproc']} CPUs: {m['cpu_model']}; {_f(m['ram_gb'], '.1f')} GB RAM; "
             f"{m['platform']}",
             f"- Python {m['python']}; protobuf backend `{m['protobuf_backend']}`; "
             + ", ".join(f"{k} {v}" for k, v in m["packages"].items() if v),
             f"- load average at start {m['load_average_start']}, at end {r['load_average_end']}",
             "", "## Goals", ""]
    lines += _goal_rows(r)
    side = r.get("side_by_side")
    if side:
        lines += ["", "Measured on the protobuf hour with everything on (tables, report, `.rrd`, "
                  "the uncertainty budget, the stiffness track); the map's cost is measured apart, below. "
                  "The notebook-style baseline (`benchmarks/notebook.py`) decodes with the `mcap` "
                  "library, demodulates the drum and frame at the pickup's speed in 0.1 s "
                  "windows and fits the damped 3-DOF steady state per pass with "
                  "`least_squares`; it writes one CSV.", "",
                  "## Side by side (protobuf hour, alternating rounds)", "",
                  "| what | times (s) | median (s) | peak RSS (MB) | command |",
                  "|---|---|---|---|---|"]
        for kind in [k for k in ("analyze", "analyze_w2", "notebook", "floor") if k in side]:
            e = side[kind]
            lines.append(f"| {kind} | {', '.join(f'{t:.2f}' for t in e['times_s'])} | "
                         f"{e['median_s']:.2f} | {_f(e['maxrss_mb'], '.0f')} | "
                         f"`{side['commands'][kind]}` |")
        lines.append(f"\nLoad average after the rounds: {side.get('load')}.")
    lines += _map_cost(r)
    if r.get("season"):
        from .season import render as season_render

        lines += season_render(r["season"])
    lines += ["", "## Inputs", "",
              "| log | size | duration | what |", "|---|---|---|---|"]
    for inp in r["inputs"].values():
        lines.append(f"| `{inp['file']}` | {inp['size_mb']:.1f} MB | {inp['duration_s']:.0f} s "
                     f"| {inp['what']} |")
    lines += ["", r["inputs_note"], "", "## End to end (`analyze`, one process)", "",
              "| log | wall (s) | real-time factor | peak RSS (MB) | load | command |",
              "|---|---|---|---|---|---|"]
    for key, e in r["end_to_end"].items():
        lines.append(f"| `{r['inputs'][key]['file']}` | {e['wall_s']:.2f} | {e['rtf']:.0f}x | "
                     f"{e['maxrss_mb']:.0f} | {e['load']} | `{e['command']}` |")
    st = r["stages"]
    lines += ["", f"## Stage shares (protobuf hour, in process: {st['total_s']:.2f} s, "
              f"{st['rtf']:.0f}x real time, load {st['load']})", "",
              "Stage functions timed inside one `run_analyze` call "
              "(each stage without the stages inside it, through the chain's hooks).", "",
              "| stage | seconds | share | CPU seconds | calls | peak memory rise (MB) |",
              "|---|---|---|---|---|---|"]
    cpu = st.get("stages_cpu_s", {})
    for name, sec in st["stages_s"].items():
        c = f"{cpu[name]:.2f}" if name in cpu else ""
        lines.append(f"| {STAGE_LABELS.get(name, name)} | {sec:.2f} | "
                     f"{100 * sec / st['total_s']:.1f} % | {c} | {st['calls'][name]} | "
                     f"{st['peak_rise_mb'][name]:.0f} |")
    other_cpu = (f"{st['total_cpu_s'] - sum(cpu.values()):.2f}"
                 if "total_cpu_s" in st and cpu else "")
    lines.append(f"| other (hashing, result assembly) | {st['other_s']:.2f} | "
                 f"{100 * st['other_s'] / st['total_s']:.1f} % | {other_cpu} | | |")
    prof = st.get("profile")
    if prof:
        lines += ["", f"### Profile of the slowest stage: {prof['stage']} "
                  f"({prof['calls']} of its {prof['calls_recorded']} calls run again under "
                  f"cProfile, {prof['seconds_profiled']:.2f} s)", "",
                  "Top functions by own time:", "",
                  "| function | calls | own s | cumulative s |", "|---|---|---|---|"]
        for fn, nc, tt, ct in prof["top_tottime"]:
            lines.append(f"| `{fn}` | {nc} | {tt:.3f} | {ct:.3f} |")
        lines += ["", "Top by cumulative time:", "",
                  "| function | calls | own s | cumulative s |", "|---|---|---|---|"]
        for fn, nc, tt, ct in prof["top_cumtime"]:
            lines.append(f"| `{fn}` | {nc} | {tt:.3f} | {ct:.3f} |")
    lines += ["", "## Decode floor", "",
              "The MCAP decoded into numpy arrays with the `mcap` library alone "
              "(reader + decoder factories, samples collected per topic and joined).", "",
              "| log | NonSeekingReader (s) | make_reader (s) | floor (s) | load |",
              "|---|---|---|---|---|"]
    for key, f in r["floor"].items():
        lines.append(f"| `{r['inputs'][key]['file']}` | {f['nonseeking']['median_s']:.2f} | "
                     f"{f['seeking']['median_s']:.2f} | {f['floor_s']:.2f} | {f['load']} |")
    ra = r["ratios"]
    lines += ["", f"- end to end / floor (protobuf hour): {_f(ra['end_to_end_over_floor'])}x "
              f"(`analyze` command), {_f(ra['in_process_over_floor'])}x (in process)",
              f"- pipeline reading (`pipeline.io.read`) / floor: {_f(ra['read_over_floor'])}x",
              "", "## Protobuf fast path (`pipeline.io.mcap.fast_protobuf`)", ""]
    fpth = r["fast_path"]
    if fpth.get("applied"):
        lines += [f"`pipeline.io.read` of the protobuf hour: generic {fpth['generic_read_s']:.2f} s, "
                  f"fast path {fpth['fast_read_s']:.2f} s: {fpth['speedup']:.2f}x "
                  f"(medians of {len(fpth['generic_times_s'])}); recording identical: "
                  f"{fpth['identical_recording']}. The generic path: the same `read` with the "
                  "fast decoder factory declining every schema (`benchmarks/fastpath.py`)."]
    else:
        lines.append(f"Not measured: {fpth.get('why', '')}")
    mem = r["memory"]
    lines += ["", "## Memory", "",
              "| what | peak RSS (MB) | wall (s) |", "|---|---|---|"]
    for key in ("hour_read", "ten_hours_read"):
        e = mem.get(key)
        if e:
            lines.append(f"| {e['what']} | {e['maxrss_mb']:.0f} | {e['wall_s']:.1f} |")
    for key, what in (("ten_hours_peak", "`analyze` of the 10-hour log"),
                      ("day_peak", "`analyze` of the 24-hour log")):
        e = mem.get(key)
        if e:
            dated = f" (measured apart at {e.get('measured_utc')})" if e.get("carried") else ""
            lines.append(f"| {what}, `/usr/bin/time -v`{dated} | {e['maxrss_mb']:.0f} | "
                         f"{e['wall_s']:.1f} |")
    ten = mem.get("ten_hours_analyze") or {}
    if ten.get("stages"):
        s10 = ten["stages"]
        lines += ["", f"Stages of the 10-hour `analyze` ({s10['total_s']:.0f} s in process, "
                  f"peak {s10['peak_mb']:.0f} MB):", "",
                  "| stage | seconds | peak memory rise (MB) |", "|---|---|---|"]
        for name, sec in s10["stages_s"].items():
            lines.append(f"| {STAGE_LABELS.get(name, name)} | {sec:.1f} | "
                         f"{s10['peak_rise_mb'][name]:.0f} |")
    lines += ["", mem.get("note", "")]
    w = r["workers"]
    lines += ["", f"## Local scale-out: {w['n_files']} files ({w['folder']})", "",
              "| workers | wall (s) | speed-up | load |", "|---|---|---|---|"]
    base = w["runs"][0]["wall_s"]
    for run in w["runs"]:
        lines.append(f"| {run['workers']} | {run['wall_s']:.2f} | {base / run['wall_s']:.2f}x | "
                     f"{run['load']} |")
    lines += ["", f"Tables identical between 1 and 2 workers: {w['identical_tables']}.", "",
              "## What bounds the figures", ""]
    lines += [f"- {b}" for b in r.get("bounds", [])]
    lines += ["", "## Commands", ""] + [f"- `{c}`" for c in r["commands"]] + [""]
    return "\n".join(lines)


def write(results: dict, folder: Path) -> None:
    """``results.json`` and ``RESULTS.md`` in ``folder``, each atomically."""
    with atomic_open(folder / "results.json", "w", encoding="utf-8") as fh:
        json.dump(results, fh, indent=1, sort_keys=False, default=str)
        fh.write("\n")
    with atomic_open(folder / "RESULTS.md", "w", encoding="utf-8") as fh:
        fh.write(render(results))

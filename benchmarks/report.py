"""``benchmarks/RESULTS.md`` from the results dict (written atomically with the JSON)."""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.io.atomic import atomic_open

GOAL_RTF = 1500.0
GOAL_FLOOR_RATIO = 1.6
GOAL_10H_MB = 2048.0
STAGE_LABELS = {"ingest": "ingest (`pipeline.io.read`)", "Rerun": "Rerun (`.rrd`)",
                "report": "report section (`file_section`: figures)",
                "tables": "tables (CSV, Parquet), summary, report page",
                "viewer data": "viewer data (traces)"}


def _f(v, fmt: str = ".2f", none: str = "n/a") -> str:
    return none if v is None else format(v, fmt)


def _goal_rows(r: dict) -> list[str]:
    e2e = r.get("end_to_end", {})
    pb = e2e.get("hour_protobuf", {})
    staged = r.get("stages", {})
    floor = r.get("floor", {}).get("hour_protobuf", {})
    mem = r.get("memory", {})
    rows = ["| goal | measured | met |", "|---|---|---|"]
    rtf = pb.get("rtf")
    rtf_warm = staged.get("rtf")
    rows.append(f"| >= {GOAL_RTF:.0f}x real time end to end, one core, protobuf hour | "
                f"{_f(rtf, '.0f')}x (`analyze` command, {_f(pb.get('wall_s'))} s); "
                f"{_f(rtf_warm, '.0f')}x in process ({_f(staged.get('total_s'))} s) | "
                f"{'yes' if rtf and rtf >= GOAL_RTF else 'no'} |")
    ratio = r.get("ratios", {}).get("end_to_end_over_floor")
    rows.append(f"| <= {GOAL_FLOOR_RATIO}x the decode floor | {_f(ratio)}x "
                f"(floor {_f(floor.get('floor_s'))} s, {floor.get('floor_reader', '')}) | "
                f"{'yes' if ratio and ratio <= GOAL_FLOOR_RATIO else 'no'} |")
    ten = mem.get("ten_hours_analyze") or {}
    ten_read = mem.get("ten_hours_read") or {}
    if ten.get("maxrss_mb") is not None:
        peak, what = ten["maxrss_mb"], "`analyze` of the 10-hour log"
    else:
        peak, what = None, "`analyze` not run (see below)"
    shown = f"{peak:.0f} MB peak RSS" if peak is not None else "no peak"
    rows.append(f"| 10 hours within {GOAL_10H_MB:.0f} MB | {shown}, {what}; "
                f"reading alone {_f(ten_read.get('maxrss_mb'), '.0f')} MB | "
                f"{'yes' if peak and peak <= GOAL_10H_MB else ('no' if peak else 'not measured')} |")
    growth = mem.get("growth")
    if growth:
        rows.append(f"| memory not growing beyond the recording's own arrays | "
                    f"peak grows {growth['peak_growth_mb']:.0f} MB from 1 h to 10 h, the "
                    f"recording's arrays {growth['array_growth_mb']:.0f} MB "
                    f"(ratio {growth['ratio']:.2f}; {growth['what']}) | "
                    f"{'yes' if growth['ratio'] <= 1.25 else 'no'} |")
    return rows


def render(r: dict) -> str:
    m = r["machine"]
    lines = ["# Benchmark results", "",
             f"Written by `{r.get('invocation', 'python -m benchmarks.run')}` "
             f"(`make bench` runs it without `--full`) at {r['finished_utc']}, "
             f"in {r['bench_wall_s']:.0f} s (without `--full`'s 10-hour `analyze`: about "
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
              "(the outermost timed stage gets the time).", "",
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
              "", "## Protobuf fast path (`pipeline.io.fast_protobuf`)", ""]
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
    for key in ("hour_read", "ten_hours_read", "ten_hours_analyze"):
        e = mem.get(key)
        if e:
            lines.append(f"| {e['what']} | {e['maxrss_mb']:.0f} | {e['wall_s']:.1f} |")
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

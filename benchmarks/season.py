"""``python -m benchmarks.season`` (``make bench-season``): a season's site store, queried.

A season of 1000 one-hour logs: their cell passes (simulated rows, in the
store's own schema, :func:`pipeline.outputs.map.tables.cell_pass_table`) are
written as the site's store writes them (``DIR/site/cell_passes/day=/machine=/
SHA.parquet``, 50 days of 20 hours, two machines). Each hour rolls one of 20
lots (120 m x 40 m of 0.5 m cells) with 4 passes over a strip of about 8,500
cells (34,000 cell passes, an hour's work of a 2 m drum at 4 km/h).

Then, in a child process (its wall time and peak resident memory), ``duckdb``
reads the store in place and computes one lot's statistics as the pipeline
does (:mod:`pipeline.site.merge`): the cells' pass counts and last ``k1`` and
modulus (the latest pass in time over every log), the shares of the lot's area
at the pass and stiffness targets, the compaction curve per pass number, and
the curve by day. Goals: <= 5 s, <= 2 GB. The figures go to ``season.json``
beside ``RESULTS.md`` (and into ``results.json``/``RESULTS.md`` when present).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent
LOGS, LOTS, CELL_M = 1000, 20, 0.5
LOT_COLS, LOT_ROWS = 240, 80  # 120 m x 40 m
STRIP_CELLS, PASSES = 8500, 4
E0_M, N0_M = 691_000.0, 5_334_000.0
T0_NS = 1_780_300_800_000_000_000
GOAL_S, GOAL_MB = 5.0, 2048.0


def _lot_origin(lot: int) -> tuple[int, int]:
    """Column and row (site grid) of a lot's south-west cell."""
    return (int(E0_M / CELL_M) + (lot % 5) * (LOT_COLS + 20),
            int(N0_M / CELL_M) + (lot // 5) * (LOT_ROWS + 20))


def _hour(k: int, rng: np.random.Generator):
    """The cell passes of hour ``k`` as a pyarrow table (the store's schema)."""
    import pyarrow as pa

    lot = k % LOTS
    c0, r0 = _lot_origin(lot)
    start = int(rng.integers(0, LOT_COLS * LOT_ROWS - STRIP_CELLS))
    idx = np.arange(start, start + STRIP_CELLS)
    col, row = c0 + idx % LOT_COLS, r0 + idx // LOT_COLS
    cell = np.tile(row * 10**8 + col, PASSES)
    n = cell.size
    t0 = T0_NS + (k // 20) * 86_400 * 10**9 + (k % 20) * 3_600 * 10**9
    t_ns = t0 + np.repeat(np.arange(PASSES), STRIP_CELLS) * 900 * 10**9 \
        + np.tile(idx - start, PASSES) * 10**8
    coverage = np.repeat(np.arange(1, PASSES + 1), STRIP_CELLS)
    k1 = 3e7 * (1 - 0.5 * 0.5 ** (coverage - 1)) * np.exp(rng.normal(0, 0.1, n))
    e_star = k1 * 1.6  # Pa per N/m, about the pipeline's formula for a 2 m drum
    f = pa.array
    sha = f"{k:064x}"
    machine = "roller-a" if k % 2 == 0 else "roller-b"
    day = (dt.datetime(2026, 6, 1) + dt.timedelta(days=k // 20)).strftime("%Y-%m-%d")
    table = pa.table({
        "cell_id": f(cell, pa.int64()), "easting_m": (cell % 10**8 + 0.5) * CELL_M,
        "northing_m": (cell // 10**8 + 0.5) * CELL_M, "epsg": f(np.full(n, 32632), pa.int32()),
        "t_ns": f(t_ns, pa.int64()),
        "time_utc": f(np.datetime_as_string(t_ns.astype("datetime64[ns]"), "us")),
        "input_pass": f(coverage, pa.int64()), "k1_n_per_m": k1, "k1_low_n_per_m": 0.95 * k1,
        "k1_high_n_per_m": 1.05 * k1, "k1_source": f(["track"] * n),
        "plane_modulus_mn_per_m2": e_star / 1e6, "plane_modulus_low_mn_per_m2": 0.75 * e_star / 1e6,
        "plane_modulus_high_mn_per_m2": 1.3 * e_star / 1e6, "cmv": rng.uniform(5, 40, n),
        "omega_rad_s": np.full(n, 264.0), "a1_mm": np.full(n, 1.1), "mode": f(["vibratory"] * n),
        "gnss_quality": f(np.full(n, 4), pa.int64()), "gnss_std_m": np.full(n, 0.02),
        "analysis_pass": f(coverage, pa.int64()), "source": f([f"hour{k:04d}.mcap"] * n),
        "sha256": f([sha] * n), "machine_id": f([machine] * n)})
    return table, day, machine, sha


def build(out: Path, log=print) -> dict:
    """Write the season's store under ``out`` (skipped when it is there)."""
    import pyarrow.parquet as pq

    from pipeline.site import store

    done = out / "site" / "season.done"
    if done.exists():
        return json.loads(done.read_text())
    rng = np.random.Generator(np.random.PCG64(2026))
    t = time.perf_counter()
    rows = 0
    for k in range(LOGS):
        table, day, machine, sha = _hour(k, rng)
        path = store.site_dir(out) / store.part_path("cell_passes", day, machine, sha)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, path, compression="zstd")
        rows += table.num_rows
        if k % 200 == 199:
            log(f"{k + 1} of {LOGS} hours written")
    size = sum(p.stat().st_size for p in (out / "site").rglob("*.parquet"))
    info = {"logs": LOGS, "cell_passes": rows, "store_mb": size / 1e6,
            "write_s": time.perf_counter() - t}
    done.write_text(json.dumps(info))
    return info


LOT_SQL = """
WITH cp AS MATERIALIZED (
  SELECT cell_id, t_ns, day, k1_n_per_m, plane_modulus_mn_per_m2 * (1 - 0.09) AS modulus,
    row_number() OVER (PARTITION BY cell_id ORDER BY t_ns) AS pass
  FROM read_parquet('{glob}', hive_partitioning = true)
  -- the lot's bounding box first: the files' own statistics skip every other lot's
  WHERE easting_m BETWEEN {e0} AND {e1} AND northing_m BETWEEN {n0} AND {n1})
SELECT 'cells' AS what, to_json(struct_pack(
    cells := count(*), at_passes := count(*) FILTER (WHERE passes >= 4),
    at_k1 := count(*) FILTER (WHERE k1_last >= 2.8e7), k1_mean := avg(k1_last),
    k1_sd := stddev_samp(k1_last), modulus_mean := avg(modulus_last))) AS result
FROM (SELECT cell_id, count(*) AS passes, arg_max(k1_n_per_m, t_ns) AS k1_last,
        arg_max(modulus, t_ns) AS modulus_last FROM cp GROUP BY cell_id)
UNION ALL
SELECT 'curve', to_json(list(struct_pack(pass := pass, cells := n, k1 := k1) ORDER BY pass))
FROM (SELECT pass, count(*) AS n, avg(k1_n_per_m) AS k1 FROM cp GROUP BY pass)
UNION ALL
SELECT 'by_day', to_json(list(struct_pack(day := day, cells := n, k1 := k1) ORDER BY day))
FROM (SELECT day, count(DISTINCT cell_id) AS n, avg(k1_n_per_m) AS k1 FROM cp GROUP BY day)
"""


def query(out: Path, lot: int = 7) -> dict:
    """One lot's statistics from the season's store (run in the child)."""
    import duckdb

    c0, r0 = _lot_origin(lot)
    sql = LOT_SQL.format(glob=str(out / "site" / "cell_passes" / "**" / "*.parquet"),
                         e0=c0 * CELL_M, e1=(c0 + LOT_COLS) * CELL_M, n0=r0 * CELL_M,
                         n1=(r0 + LOT_ROWS) * CELL_M)
    t = time.perf_counter()
    con = duckdb.connect()
    con.execute("SET memory_limit = '1GB'")
    con.execute("SET enable_progress_bar = false")
    res = {what: json.loads(v) for what, v in con.execute(sql).fetchall()}
    res["query_s"] = time.perf_counter() - t
    return res


def measure(out: Path, rounds: int = 3, log=print) -> dict:
    """Build the store, then the lot query in ``rounds`` child processes."""
    info = build(out, log)
    runs = []
    for _ in range(rounds):
        # one fresh process per round: its wall time, CPU time and peak memory
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "benchmarks.season", "--query", str(out)],
                       cwd=ROOT, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        runs.append({"wall_s": wall, "cpu_s": cpu, "maxrss_mb": after.ru_maxrss / 1024.0})
    walls = sorted(r["wall_s"] for r in runs)
    peak = max(r["maxrss_mb"] for r in runs)
    return {**info, "runs": runs, "median_wall_s": walls[len(walls) // 2], "peak_mb": peak,
            "goal_s": GOAL_S, "goal_mb": GOAL_MB,
            "met": walls[len(walls) // 2] <= GOAL_S and peak <= GOAL_MB,
            "load": os.getloadavg(), "cpus": os.cpu_count(),
            "measured_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")}


def render(s: dict) -> list[str]:
    """The season's section of ``RESULTS.md``."""
    runs = ", ".join(f"{r['wall_s']:.2f}" for r in s["runs"])
    cpus = ", ".join(f"{r['cpu_s']:.2f}" for r in s["runs"])
    return ["", "## A season's site (1000 one-hour logs' cell passes)", "",
            f"Measured {s['measured_utc']} by `python -m benchmarks.season` on {s['cpus']} CPUs "
            f"(load {[round(x, 2) for x in s['load']]}): the store holds {s['cell_passes']:,} "
            f"cell passes of {s['logs']} logs ({s['store_mb']:.0f} MB of Parquet, written in "
            f"{s['write_s']:.0f} s). One lot's statistics (pass counts, last k1 and modulus "
            "over every log, shares at target, compaction curve by pass and by day), duckdb "
            "reading the store in place, in a fresh process:", "",
            "| goal | measured | met |", "|---|---|---|",
            f"| <= {s['goal_s']:.0f} s, <= {s['goal_mb'] / 1024:.0f} GB peak | {runs} s "
            f"(median {s['median_wall_s']:.2f} s, process start and imports included); CPU "
            f"{cpus} s; peak "
            f"{s['peak_mb']:.0f} MB | {'yes' if s['met'] else 'no'} |", "",
            "The wall time is the goal's; on a machine shared with other work (see the load) "
            "the CPU time (user + system, both cores) bounds what an idle machine takes."]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.season",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--store", default=str(HERE / "inputs" / "season"),
                    help="where the season's store is built (cached)")
    ap.add_argument("--query", metavar="DIR", help="(child) run the lot query on DIR")
    args = ap.parse_args(argv)
    if args.query:
        print(json.dumps(query(Path(args.query))))
        return 0
    s = measure(Path(args.store), log=lambda m: print(m, file=sys.stderr, flush=True))
    (HERE / "season.json").write_text(json.dumps(s, indent=1) + "\n", encoding="utf-8")
    results = HERE / "results.json"
    if results.exists():
        from . import report

        r = json.loads(results.read_text(encoding="utf-8"))
        r["season"] = s
        report.write(r, HERE)
    print("\n".join(render(s)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

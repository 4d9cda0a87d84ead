"""``python -m benchmarks.heterogeneity_calibration``: the heterogeneity
test's threshold from a calibration batch, judged on a held-out one.

Both batches are :func:`tests.physics.heterogeneity_batch.hetero_plans` (four
machines, even soil and random fields of 5 % and 10 % log-RMS over 3-10 m at
2-6 km/h), from different seeds; the logs are written once under
``benchmarks/inputs/heterogeneity`` and read back by ``analyze_file`` (the
whole chain). On the calibration batches' even-soil passes a least-squares
fit of ``(log h)^2`` against ``1 / n_eff`` gives ``NULL_SPREAD^2`` (slope)
and ``NULL_DRIFT^2`` (intercept, at least 0); the threshold at the stated
false-alarm rate is then ``exp(z_(1-alpha) sqrt(NULL_SPREAD^2 / n_eff +
NULL_DRIFT^2))``. Printed: the fit, the false-alarm rate on even soil and the
miss rate at 5 % and 10 % RMS, in sample and out of sample, per machine,
with the fitted spreads (the module's constants are these, rounded up).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from pipeline.fit import heterogeneity as het
from tests.physics.heterogeneity_batch import (
    CALIBRATION_SEEDS,
    HELD_OUT_SEED,
    KINDS,
    N_LOGS,
    hetero_plans,
    pass_level,
)
from tests.physics.honesty_batch import analyzed_files, write_logs

FOLDER = Path(__file__).resolve().parent / "inputs" / "heterogeneity"


def batch_tests(seed: int, prefix: str) -> list[dict]:
    """Per pass of the batch: machine, field_sd, ratio, n_eff, noise."""
    logs = write_logs(FOLDER, hetero_plans(seed, N_LOGS, prefix))
    out = []
    for name, passes in analyzed_files(logs).items():
        for result, truth in passes:
            tr = result.track
            if tr is None:
                out.append({"log": name, "kind": name.split("-")[-1], "sd": pass_level(truth),
                            "ratio": math.nan, "n_eff": 0.0, "noise": math.nan})
                continue
            h = het.heterogeneity_test(tr.t_s, tr.k1_n_per_m, tr.resolution_s)
            out.append({"log": name, "kind": name.split("-")[-1], "sd": pass_level(truth),
                        "ratio": h.ratio, "n_eff": h.n_eff, "noise": h.noise_rel_std,
                        "status": result.status})
    return out


def null_fit(rows: list[dict]) -> tuple[float, float]:
    """``(spread, drift)``: ``(log h)^2 = spread^2 / n_eff + drift^2`` fitted by
    least squares over the even-soil passes with a test (both at least 0)."""
    even = [r for r in rows if r["sd"] == 0 and np.isfinite(r["ratio"])]
    y = np.array([math.log(r["ratio"]) ** 2 for r in even])
    x = np.array([1.0 / r["n_eff"] for r in even])
    (slope, icpt), *_ = np.linalg.lstsq(np.stack([x, np.ones_like(x)], axis=1), y, rcond=None)
    if icpt < 0:
        icpt, slope = 0.0, float(np.sum(x * y) / np.sum(x * x))
    return math.sqrt(max(slope, 0.0)), math.sqrt(icpt)


def tail_drift(rows: list[dict], spread: float, alpha: float) -> float:
    """The least ``drift`` at which no more than ``alpha`` of the even-soil
    passes (rounded down) exceed the threshold, with ``spread`` fixed."""
    z = het.norm.isf(alpha)
    need = sorted((math.sqrt(max(0.0, (math.log(r["ratio"]) / z) ** 2
                                 - spread**2 / r["n_eff"]))
                   for r in rows if r["sd"] == 0 and np.isfinite(r["ratio"])), reverse=True)
    return need[int(alpha * len(need))]


def rates(rows: list[dict], spread: float, drift: float, alpha: float) -> dict:
    """Per machine (and all): passes, false alarms on even soil, misses at 5 % and 10 %."""
    out = {}
    for kind in (*KINDS, "all"):
        sel = [r for r in rows if kind in ("all", r["kind"])]
        fig = {}
        for sd in (0.0, 0.05, 0.10):
            rs = [r for r in sel if r["sd"] == sd]
            called = [np.isfinite(r["ratio"])
                      and r["ratio"] > het.threshold(r["n_eff"], alpha, spread, drift)
                      for r in rs]
            fig[sd] = (int(sum(called)), len(rs))
        out[kind] = fig
    return out


def _table(title: str, fig: dict) -> list[str]:
    lines = [f"**{title}**", "",
             "| machine | false alarms, even soil | missed at 5 % RMS | missed at 10 % RMS |",
             "|---|---|---|---|"]
    for kind, f in fig.items():
        fa, m5, m10 = f[0.0], f[0.05], f[0.10]
        lines.append(f"| {kind} | {fa[0]}/{fa[1]} ({100 * fa[0] / max(fa[1], 1):.1f} %) | "
                     f"{m5[1] - m5[0]}/{m5[1]} ({100 * (1 - m5[0] / max(m5[1], 1)):.1f} %) | "
                     f"{m10[1] - m10[0]}/{m10[1]} ({100 * (1 - m10[0] / max(m10[1], 1)):.1f} %) |")
    return lines + [""]


def main() -> None:
    t0 = time.time()
    cal = [r for seed in CALIBRATION_SEEDS for r in batch_tests(seed, f"hetcal{seed}-")]
    held = batch_tests(HELD_OUT_SEED, f"hetheld{HELD_OUT_SEED}-")
    spread, drift = null_fit(cal)
    alpha = het.FALSE_ALARM_RATE
    tail = tail_drift(cal, het.NULL_SPREAD, alpha)
    even = [r for r in cal if r["sd"] == 0 and np.isfinite(r["ratio"])]
    z = [math.sqrt(r["n_eff"]) * math.log(r["ratio"]) for r in even]
    lines = [
        f"Written by `python -m benchmarks.heterogeneity_calibration` in {time.time() - t0:.0f} s.",
        "",
        f"Calibration batches: seeds {', '.join(map(str, CALIBRATION_SEEDS))}, {len(cal)} "
        f"passes; held-out batch: seed {HELD_OUT_SEED}, {len(held)} passes ({N_LOGS} logs "
        f"each, machines {', '.join(KINDS)} in turn).",
        "",
        f"Even-soil passes of the calibration batches with a test: {len(even)}; "
        f"`sqrt(n_eff) log h`: mean {np.mean(z):+.3f}, RMS {np.sqrt(np.mean(np.square(z))):.3f}"
        f" (theory 0.5); `n_eff` {min(r['n_eff'] for r in even):.0f} to "
        f"{max(r['n_eff'] for r in even):.0f}; short-lag noise "
        f"{100 * min(r['noise'] for r in even):.2f} to {100 * max(r['noise'] for r in even):.2f} "
        f"%; largest `h` {max(r['ratio'] for r in even):.3f}.",
        "",
        f"Fit of `(log h)^2 = NULL_SPREAD^2 / n_eff + NULL_DRIFT^2`: NULL_SPREAD {spread:.3f}, "
        f"NULL_DRIFT {drift:.4f}. That drift leaves the stated rate unmet in sample (the "
        f"slow wander sits in a few logs, not in every pass): the drift at which no more "
        f"than {100 * alpha:g} % of the even-soil passes exceed the threshold, with "
        f"NULL_SPREAD {het.NULL_SPREAD}, is {tail:.4f}. In the module: NULL_SPREAD "
        f"{het.NULL_SPREAD}, NULL_DRIFT {het.NULL_DRIFT}. Stated "
        f"false-alarm rate {100 * alpha:g} %: threshold `h* = exp({het.norm.isf(alpha):.3f} "
        f"sqrt({het.NULL_SPREAD}^2 / n_eff + {het.NULL_DRIFT}^2))`, "
        f"{het.threshold(30):.3f} at n_eff 30, {het.threshold(100):.3f} at 100, "
        f"{het.threshold(300):.3f} at 300. Rates below with the module's constants.",
        "",
    ]
    lines += _table("In sample (calibration batches)",
                    rates(cal, het.NULL_SPREAD, het.NULL_DRIFT, alpha))
    lines += _table("Out of sample (held-out batch)",
                    rates(held, het.NULL_SPREAD, het.NULL_DRIFT, alpha))
    lines += ["Per pass: batch, log, field_sd, ratio h, threshold, n_eff, short-lag noise (%)",
              "", "```"]
    for name, rows in (("cal", cal), ("held", held)):
        for r in rows:
            lines.append(f"{name} {r['log']} {r['sd']:.2f} {r['ratio']:.3f} "
                         f"{het.threshold(r['n_eff']):.3f} {r['n_eff']:.0f} "
                         f"{100 * r['noise']:.3f}")
    lines += ["```", ""]
    text = "\n".join(["# Heterogeneity test: calibration", "", *lines])
    (Path(__file__).resolve().parent / "heterogeneity_calibration.md").write_text(text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()

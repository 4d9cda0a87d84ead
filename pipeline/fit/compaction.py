"""The compaction curve of one file: ``k1`` pass by pass, the gain of each pass
and the plateau call that tells the crew when further passes stop paying."""

from __future__ import annotations

import math

import numpy as np

from ..model.priors import Z95
from ..results.fit import CompactionCurve, PassResult

#: A pass adding less than this (with its 95 % upper bound) means compaction has
#: levelled off (%).
PLATEAU_THRESHOLD_PCT = 2.0


def _log_sigma(k1: float, lo: float, hi: float) -> float:
    """1-sigma of ``log k1`` from a 95 % interval (symmetric in log)."""
    if not (np.isfinite(lo) and np.isfinite(hi) and lo > 0 and hi > lo):
        return math.inf
    return (math.log(hi) - math.log(lo)) / (2.0 * Z95)


def _pass_sigma(r: PassResult, k1: float, lo: float, hi: float) -> float:
    s = float(r.row.get("k1_rel_std_pass", math.nan))
    return s if np.isfinite(s) and s > 0 else _log_sigma(k1, lo, hi)


def compaction_curve(results: list[PassResult],
                     threshold_pct: float = PLATEAU_THRESHOLD_PCT) -> CompactionCurve:
    """``k1`` against pass number with intervals, gain per pass and a plateau call.

    Only ``ok`` passes with a finite ``k1`` enter. The gain of a pass is
    ``k1_i / k1_prev - 1`` over the previous fitted pass; its interval combines
    both passes' own uncertainties (noise and tracking) in log space: the
    machine file's and the sensors' tolerances are common to the passes of a
    file and cancel in the ratio.

    Parameters
    ----------
    results : list of PassResult
        The passes of one file, any order.
    threshold_pct : float, optional
        Gain below which the last pass counts as not worth repeating (%).
    """
    rows = sorted((r for r in results if r.status == "ok"), key=lambda r: r.pass_no)
    rows = [r for r in rows if np.isfinite(float(r.row.get("k1_n_per_m", math.nan)))]
    n = len(rows)
    k1 = np.array([float(r.row["k1_n_per_m"]) for r in rows])
    lo = np.array([float(r.row.get("k1_low_n_per_m", math.nan)) for r in rows])
    hi = np.array([float(r.row.get("k1_high_n_per_m", math.nan)) for r in rows])
    # passes of one file share the machine and its sensors: what they share
    # (m1 above all) cancels in a gain, so the gain carries the per-pass part
    sig = np.array([_pass_sigma(r, a, b, c) for r, a, b, c in zip(rows, k1, lo, hi,
                                                                   strict=True)])
    gain = np.full(n, np.nan)
    glo = np.full(n, np.nan)
    ghi = np.full(n, np.nan)
    for i in range(1, n):
        d = math.log(k1[i] / k1[i - 1])
        s = math.hypot(sig[i], sig[i - 1])
        gain[i] = 100.0 * math.expm1(d)
        glo[i] = 100.0 * math.expm1(d - Z95 * s) if np.isfinite(s) else -100.0
        ghi[i] = 100.0 * math.expm1(d + Z95 * s) if np.isfinite(s) else math.inf
    pass_no = np.array([r.pass_no for r in rows], dtype=int)
    plateau, message = _call(pass_no, gain, glo, ghi, threshold_pct)
    return CompactionCurve(pass_no, k1, lo, hi, gain, glo, ghi, plateau, float(threshold_pct),
                           message)


def _call(pass_no, gain, glo, ghi, thr) -> tuple[bool, str]:
    if pass_no.size == 0:
        return False, "no pass was fitted: no compaction curve"
    if pass_no.size == 1:
        return False, f"only pass {pass_no[0]} was fitted: no gain to judge yet"
    p, q = pass_no[-1], pass_no[-2]
    g = (f"pass {p} added {gain[-1]:+.1f} % to k1 over pass {q} "
         f"(95 %: {glo[-1]:+.1f} to {ghi[-1]:+.1f} %)")
    if ghi[-1] < thr:
        return True, (f"{g}: less than {thr:g} % within its uncertainty; compaction has "
                      "levelled off, further passes add little")
    if glo[-1] > thr:
        return False, f"{g}: still gaining more than {thr:g} %, another pass is worthwhile"
    return False, (f"{g}: cannot yet tell whether the gain is below {thr:g} %; "
                   "another pass will tell")

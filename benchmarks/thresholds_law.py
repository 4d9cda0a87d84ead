"""The damping law's threshold in the table of ``benchmarks.thresholds``.

``pipeline.fit.damping_law.LAW_DECIDED_CHI2`` decides a soil's damping law
from its sweeps where the other law's refit misfits them by that likelihood
ratio. It was set on the logs of ``tests/physics/test_k1_damping_law.py``
(``PLANS``: three loss-factor soils, three with the pulse, three viscous
soils through stiffness x2); out of sample are that test's held-out logs
(three machines, loss factors and viscous soils, late pulses) and the
robustness batch (viscous soils). A false alarm is a law decided against the
soil's own (a viscous soil read as a loss factor, or the reverse); a miss an
``ok`` pass whose interval does not cover its truth.
"""

from __future__ import annotations

from pipeline.fit.damping_law import LAW_DECIDED_CHI2
from tests.physics import honesty_batch as hb
from tests.physics import test_k1_damping_law as law_test

__all__ = ["law_batches", "law_row"]


def _lossy(plan: dict) -> bool:
    return any(k == "loss_factor" and v for k, v in plan["soil_extra"])


def law_batches(analyzed, cache) -> tuple[list[dict], list[dict]]:
    """The in-sample and held-out damping-law logs' rows (``analyzed`` and
    ``cache`` are :mod:`benchmarks.thresholds`' ``_analyzed`` and ``CACHE``)."""
    out = []
    for name, plans in (("k1-damping-law", law_test.PLANS),
                        ("k1-damping-law-held-out", law_test.held_out_plans())):
        rows = analyzed(name, hb.write_logs(cache / name, plans))
        out.append([dict(r, lossy=_lossy(r["truth"]["plan"])) for file_rows in rows
                    for r in file_rows])
    return out[0], out[1]


def _counts(batch, k1_outcome) -> tuple[tuple[int, int], tuple[int, int]]:
    wrong = [r for r in batch if r.get("damping_law") == ("viscous" if r.get("lossy")
                                                         else "loss_factor")]
    decided = [r for r in batch if r.get("damping_law") in ("viscous", "loss_factor")]
    ok = [r for r in batch if r["status"] == "ok"]
    return (len(wrong), len(decided)), (sum(not k1_outcome(r)[0] for r in ok), len(ok))


def law_row(in_sample, held_out, robustness, rate, k1_outcome) -> str:
    """The table's line for :data:`LAW_DECIDED_CHI2`."""
    fa_in, miss_in = _counts(in_sample, k1_outcome)
    fa_out, miss_out = _counts(held_out, k1_outcome)
    fa_rob, _ = _counts(robustness, k1_outcome)
    bad = (fa_out[0] + fa_rob[0]) > 0.05 * max(fa_out[1] + fa_rob[1], 1) \
        or miss_out[0] > 0.05 * max(miss_out[1], 1)
    return (f"| damping law decided (`pipeline/fit/damping_law.py` LAW_DECIDED_CHI2) | "
            f"{LAW_DECIDED_CHI2:g} (likelihood ratio) | the sweeps decide the soil's damping "
            "law where the other law's refit misfits them by more; else `either`, the "
            "interval reaching both | `test_k1_damping_law.py` PLANS (loss-factor soils fit "
            "both within 8, strongly damped viscous soils reject the loss factor by 290-950) | "
            f"{rate(*fa_in)} decided against the soil's law | {rate(*miss_in)} ok passes not "
            f"covered | {rate(*fa_out)} held-out, {rate(*fa_rob)} robustness (viscous) | "
            f"{rate(*miss_out)} held-out ok passes not covered | "
            + ("FAILS out of sample" if bad else "holds out of sample") + " |")

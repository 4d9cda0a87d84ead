"""The ideal batch from the independent simulator: the model's own world
(bilateral soil, the machine exactly as its file, calibrated), 60 passes
through the whole chain. The fit must stay as precise as on its own engine's
data, and a deliberate error in the fit's engine must make this test fail.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.fit import problem
from pipeline.model import omega_n3

from .honesty_batch import (
    LogPlan,
    PassPlan,
    analyze_logs,
    cache_folder,
    covered,
    machine_file,
    write_logs,
)

N_LOGS = 15
#: Goals: median |error| and coverage of the data's 95 % intervals.
MEDIAN_GOAL = 0.001
COVERAGE_GOAL = 0.90


def ideal_plans(n_logs: int = N_LOGS, seed: int = 60) -> list[LogPlan]:
    rng = np.random.default_rng(seed)
    plans = []
    for i in range(n_logs):
        kind = "heavy" if i % 4 == 3 else "paper"
        m = machine_file(kind)
        passes = []
        for _ in range(4):
            k1 = float(np.exp(rng.uniform(np.log(1e7), np.log(8e7))))
            passes.append(PassPlan(k1, float(rng.uniform(0.05, 0.3)),
                                   float(rng.uniform(1.5, 2.3)) * omega_n3(m, k1),
                                   float(rng.uniform(2.0, 5.0)), float(rng.uniform(2.0, 5.0)),
                                   t_steady=4.0, unilateral=False))
        plans.append(LogPlan(f"ideal{i:02d}", kind, {}, 1.0, 1.0, tuple(passes),
                             drum_noise=float(rng.uniform(0.05, 0.5)),
                             lag_s=float(rng.uniform(0.02, 0.06)), markers=bool(i % 2),
                             seed=600 + i, tolerances={"drum_gain": 0.02}))
    return plans


def _figures(logs, rows) -> tuple[float, float, list[str]]:
    errs, cov, statuses = [], [], []
    for (_, truth), file_rows in zip(logs, rows, strict=True):
        for row, tr in zip(file_rows, truth, strict=True):
            statuses.append(row["status"])
            if row["status"] == "ok":
                c, e = covered(row, tr)
                errs.append(abs(e))
                cov.append(c)
    return float(np.median(errs)), float(np.mean(cov)), statuses


@pytest.fixture(scope="module")
def logs(request):
    return write_logs(cache_folder(request, "honesty-ideal"), ideal_plans())


@pytest.mark.slow
def test_ideal_batch_keeps_its_precision(logs):
    rows = analyze_logs([p for p, _ in logs])
    med, cov, statuses = _figures(logs, rows)
    print(f"\nideal batch, independent simulator: {statuses.count('ok')}/{len(statuses)} ok, "
          f"median |error| {100 * med:.3f} %, coverage {100 * cov:.1f} %")
    assert statuses.count("ok") >= 0.9 * len(statuses)
    assert med <= MEDIAN_GOAL
    assert cov >= COVERAGE_GOAL


@pytest.mark.slow
def test_a_deliberate_engine_error_is_caught(logs, monkeypatch):
    # the fit's engine with its modal frequencies 0.4 % high: the kind of
    # shared error a batch simulated by the same engine cannot see
    real = problem.drum_poles

    def wrong(machine, k1, c1):
        poles = real(machine, k1, c1)
        return None if poles is None else dataclasses.replace(
            poles, poles=tuple(1.004 * lam for lam in poles.poles))

    monkeypatch.setattr(problem, "drum_poles", wrong)
    sub = logs[:4]
    rows = analyze_logs([p for p, _ in sub], workers=1)
    med, cov, _ = _figures(sub, rows)
    print(f"\nwith the engine's frequencies 0.4 % high: median |error| {100 * med:.3f} %, "
          f"coverage {100 * cov:.1f} %")
    assert med > MEDIAN_GOAL or cov < COVERAGE_GOAL

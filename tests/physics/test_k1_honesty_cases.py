"""The departures a new user met on logs from an outside simulator, one by
one: each gets an honest status or a ``k1`` whose interval covers the truth.

All logs come from the independent simulator (:mod:`independent`); the
machine file is the nominal one with default tolerances.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pipeline.chain import analyze_file, single_threaded_blas
from pipeline.io.csv.writer import write_csv

from .honesty_batch import LogPlan, PassPlan, cache_folder, covered, simulate_logs, write_logs

HONEST = {"not_identifiable", "loss_of_contact", "model_misfit", "bad_data"}


def _plans() -> list[LogPlan]:
    lin = dict(unilateral=False)
    return [
        LogPlan("gains", "paper", {}, 1.04, 0.97,
                tuple(PassPlan(k, 0.15, 264.0, 4.0, 4.0, **lin) for k in (1.4e7, 2.8e7, 4.2e7)),
                seed=1),
        LogPlan("machine_off", "paper", dict(k2=1.15, k3=0.9, m2=1.05, c2=2.0, c3=2.0), 1.0,
                1.0, tuple(PassPlan(k, 0.15, 264.0, 4.0, 4.0, **lin)
                           for k in (1.2e7, 2.5e7, 4.5e7)), seed=2),
        LogPlan("uplift_in_crossing", "paper", {}, 1.0, 1.0,
                (PassPlan(2e7, 0.12, 264.0, 3.0, 3.0), PassPlan(3e7, 0.12, 264.0, 3.0, 3.0)),
                seed=3),
        LogPlan("stiff_300", "paper", {}, 1.0, 1.0, (PassPlan(3e7, 0.15, 300.0, 4.0, 4.0),),
                seed=4),
        LogPlan("noisy_clipped", "paper", {}, 1.0, 1.0,
                (PassPlan(3.6e7, 0.12, 264.0, 4.0, 4.0, **lin),), drum_noise=3.0,
                drum_range=150.0, seed=5),
        LogPlan("ends_differ", "paper_low", {}, 1.0, 1.0,
                (PassPlan(2.3e7, 0.15, 220.0, 4.0, 4.0, gradient=0.26),), seed=6),
        LogPlan("partial_uplift", "paper", {}, 1.0, 1.0, (PassPlan(4.2e7, 0.15, 264.0, 4.0, 4.0),),
                seed=7),
        LogPlan("csv_open_end", "paper_low", {}, 1.0, 1.0,
                (PassPlan(3.3e7, 0.15, 264.0, 4.0, 4.0), PassPlan(3.3e7, 0.15, 264.0, 4.0, 4.0)),
                seed=8),
    ]


@pytest.fixture(scope="module")
def cases(request):
    single_threaded_blas()
    folder = cache_folder(request, "honesty-cases")
    plans = _plans()
    logs = write_logs(folder, plans)
    out = {}
    print("\nthe departures of the k1 honesty issue, one by one")
    for plan, (path, truth) in zip(plans, logs, strict=True):
        out[plan.name] = (_run(path), truth)
    # the two CSV cases: the last pass left open by the logger, and samples in g
    recs, truths = simulate_logs([p for p in plans if p.name == "csv_open_end"])
    rec = dataclasses.replace(recs[0], pass_markers=recs[0].pass_markers[:-1])
    write_csv(folder / "csv_open_end.csv", rec)
    out["csv_open_end"] = (_run(folder / "csv_open_end.csv"), truths[0])
    g = {n: dataclasses.replace(c, values=(c.values / 9.80665).astype(np.float32))
         for n, c in rec.channels.items()}
    write_csv(folder / "csv_in_g.csv", dataclasses.replace(rec, channels=g))
    out["csv_in_g"] = (_run(folder / "csv_in_g.csv"), truths[0])
    for name, (rows, truth) in out.items():
        for row, tr in zip(rows, truth, strict=True):
            cov, err = covered(row, tr)
            print(f"  {name:18s} true {tr['k1_up'] / 1e6:5.1f}/{tr['k1_down'] / 1e6:5.1f} MN/m "
                  f"in air {100 * tr['lifted_sweep']:4.1f} % sweep, "
                  f"{100 * tr['lifted_steady']:4.1f} % steady: {row['status']:16s} "
                  f"err {100 * err:+6.2f} % covered {cov}  {row['message'][:90]}")
    return out


def _run(path):
    fr = analyze_file(str(path))
    assert fr.status == "read", fr.reason
    return [dict(pa.result.row) for pa in fr.passes]


def _honest_or_covered(rows, truth):
    for row, tr in zip(rows, truth, strict=True):
        cov, _ = covered(row, tr)
        if row["status"] == "ok" or np.isfinite(row["k1_n_per_m"]):
            assert cov, (row["status"], row["k1_n_per_m"], tr)
        else:
            assert row["status"] in HONEST and row["message"], row["status"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["gains", "machine_off"])
def test_miscalibrated_sensors_and_machine_are_covered(cases, name):
    rows, truth = cases[name]
    _honest_or_covered(rows, truth)
    assert sum(r["status"] == "ok" for r in rows) >= 2


@pytest.mark.slow
@pytest.mark.parametrize("name", ["uplift_in_crossing", "stiff_300", "partial_uplift"])
def test_lift_off_is_named_or_covered(cases, name):
    rows, truth = cases[name]
    _honest_or_covered(rows, truth)
    for row, tr in zip(rows, truth, strict=True):
        if tr["lifted_sweep"] > 0.02 or tr["lifted_steady"] > 0.02:
            assert row["status"] != "ok" or covered(row, tr)[0]


@pytest.mark.slow
def test_clipping_in_heavy_noise_is_not_lift_off(cases):
    rows, truth = cases["noisy_clipped"]
    assert rows[0]["status"] != "loss_of_contact", rows[0]["message"]
    _honest_or_covered(rows, truth)


@pytest.mark.slow
def test_run_up_and_run_down_on_different_soil_are_a_misfit_covering_both(cases):
    rows, truth = cases["ends_differ"]
    row, tr = rows[0], truth[0]
    assert row["status"] == "model_misfit", row["status"]
    assert "varies along the lane" in row["message"]
    assert row["k1_low_n_per_m"] <= min(tr["k1_up"], tr["k1_down"])
    assert max(tr["k1_up"], tr["k1_down"]) <= row["k1_high_n_per_m"]
    assert row["k1_up_low_n_per_m"] <= tr["k1_up"] <= row["k1_up_high_n_per_m"]
    assert row["k1_down_low_n_per_m"] <= tr["k1_down"] <= row["k1_down_high_n_per_m"]


@pytest.mark.slow
def test_a_pass_left_open_by_the_logger_is_complete(cases):
    rows, truth = cases["csv_open_end"]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    _honest_or_covered(rows, truth)


@pytest.mark.slow
def test_samples_in_g_give_no_number_and_say_why(cases):
    rows, _ = cases["csv_in_g"]
    for row in rows:
        assert row["status"] != "ok"
        assert math.isnan(row["k1_n_per_m"]) and math.isnan(row["omega_n3_rad_s"])
        assert math.isnan(row["c1_ns_per_m"]) and math.isnan(row["k1_low_n_per_m"])
        assert "in g" in row["message"], row["message"]

"""``k1`` and ``c1`` at each instant from the eccentric's phase pulse, against
the independent simulator's soil (equations written out, RK4), read back
through the whole chain from MCAP: pulses timed to 10 us, a pass without a
sweep in a file whose other passes sweep, and the machine and sensors off
their file.

Figures printed (``pytest -s``): the median and RMS error of the pulse track
at the steady points, its coverage, ``c1`` against the truth, and the
sweep-less pass's ``k1``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from .honesty_batch import (
    LogPlan,
    PassPlan,
    analyzed_passes,
    cache_folder,
    machine_file,
)

pytestmark = pytest.mark.slow


def _plan(k1, steady_only=False, extra=()):
    return PassPlan(k1, 0.2, 264.0, 4.0, 4.0, t_steady=14.0, steady_only=steady_only,
                    soil_extra=extra)


SPOT = (("box_depth", 0.3), ("box_t0_s", 10.0), ("box_t1_s", 12.7), ("box_edge_s", 0.05))
PLANS = [
    LogPlan("pulse-paper", "paper_low", {}, 1.0, 1.0, (
        _plan(2e7), _plan(3e7, steady_only=True), _plan(4e7, extra=SPOT)),
        seed=81, pulse_jitter_s=10e-6),
    LogPlan("pulse-off", "paper_low", {"k2": 1.15, "k3": 0.9, "m2": 1.04, "c2": 1.8},
            1.03, 0.98, (_plan(2.5e7), _plan(3.5e7, steady_only=True), _plan(2.5e7, extra=SPOT)),
            seed=82, pulse_jitter_s=10e-6),
]


@pytest.fixture(scope="module")
def logs(request):
    return analyzed_passes(cache_folder(request, "k1-pulse"), PLANS)


def _errors(result, truth):
    tr = result.track
    assert tr is not None and tr.evidence == "pulse", (result.pass_no, result.status)
    true_k1 = np.interp(tr.t_s, truth["track_t_s"], truth["track_k1"])
    have = np.isfinite(tr.k1_n_per_m)
    err = np.log(tr.k1_n_per_m[have] / true_k1[have])
    cover = (tr.k1_low_n_per_m[have] <= true_k1[have]) & (true_k1[have]
                                                          <= tr.k1_high_n_per_m[have])
    return tr, have, err, cover


def test_pulse_track_at_every_steady_point(logs):
    """Median |error| <= 1 % with the machine file right; coverage >= 90 % always."""
    for log, passes in logs.items():
        for result, truth in passes:
            tr, have, err, cover = _errors(result, truth)
            c1_true = 2 * 0.2 * math.sqrt(truth["plan"]["k1"] * machine_file("paper_low").m1_kg)
            c1_err = np.nanmedian(tr.c1_ns_per_m) / c1_true - 1
            print(f"\n{log} pass {result.pass_no} ({result.status}, basis {tr.basis}): median "
                  f"|error| {100 * np.median(np.abs(err)):.2f} %, RMS "
                  f"{100 * np.sqrt(np.mean(err**2)):.2f} %, coverage {100 * cover.mean():.1f} %, "
                  f"median half-width {100 * np.median(np.log(tr.k1_high_n_per_m[have] / tr.k1_n_per_m[have])):.1f} %, "
                  f"c1 median {100 * c1_err:+.1f} % off the truth, {have.sum()} points")
            if log == "pulse-paper":
                assert np.median(np.abs(err)) <= 0.01
            assert cover.mean() >= 0.9


def test_pass_without_sweep_stands_on_the_pulse(logs):
    for log, passes in logs.items():
        result, truth = next((r, t) for r, t in passes if t["plan"]["steady_only"])
        row = result.row
        k, lo, hi = (row[c] for c in ("k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m"))
        true = truth["k1_steady"]
        print(f"\n{log}: pass {result.pass_no} without a sweep: {result.status}, evidence "
              f"{row['k1_evidence']}, k1 {k:.4g} [{lo:.4g}, {hi:.4g}] against {true:.4g} "
              f"({100 * (k / true - 1):+.2f} %)")
        assert result.status == "ok" and row["k1_evidence"] == "pulse"
        assert lo <= true <= hi

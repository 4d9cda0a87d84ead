"""The machine as it is: a drum sensor clipping at one-sample flat tops, and a
200 Hz logger on a 40 Hz vibrator, against the independent simulator's truth.

- (a) a linear pass clipped just below its steady peak is never
  ``loss_of_contact`` (clipping is no evidence of lift-off);
- (b) a drum that really lifts off and also clips is still ``loss_of_contact``,
  judged from its unclipped frames;
- (c) at 200 Hz and 40 Hz the unresolved and folded-onto orders are named with
  their frequencies, and contact is not judged, with a warning.

The logs come from :mod:`tests.physics.independent` (no code shared with the
fit) through :mod:`tests.physics.honesty_batch`; the machine file is the
nominal one with default tolerances.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import tests.physics.honesty_batch as hb
from pipeline.chain import analyze_file, single_threaded_blas
from pipeline.io.mcap.writer import write_mcap

K1_LINEAR = 3.0e7
K1_UPLIFT = 4.2e7  # under the paper's machine at 264 rad/s: 28 % of steady time in the air
K1_COARSE = 2.5e7


def _clipped(rec, rail: float):
    ch = rec.channels["drum_accel"]
    v = np.clip(ch.values, -rail, rail).astype(np.float32)
    return dataclasses.replace(rec, channels={**rec.channels,
                                              "drum_accel": dataclasses.replace(ch, values=v)})


def _steady_peak(rec, truth) -> float:
    """The drum's largest sample over the steady part (m/s^2)."""
    ch = rec.channels["drum_accel"]
    t = ch.times_s()
    plan = truth["plan"]
    t2 = truth["t_start_s"] + plan["t_up"]
    sel = (t > t2 + 0.5) & (t < t2 + plan["t_steady"] - 0.5)
    return float(np.max(ch.values[sel]))


def _analyze(path):
    fr = analyze_file(str(path))
    assert fr.status == "read", fr.reason
    return fr.passes[0].result.row


def _report(name, row, truth, k1_true):
    k, lo, hi = (row[c] for c in ("k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m"))
    kc, kcl, kch = (row.get(c, math.nan) for c in ("k1_contact_n_per_m",
                                                   "k1_contact_low_n_per_m",
                                                   "k1_contact_high_n_per_m"))
    err = 100 * (k / k1_true - 1) if np.isfinite(k) else math.nan
    errc = 100 * (kc / k1_true - 1) if np.isfinite(kc) else math.nan
    print(f"\n{name}: status {row['status']}, k1 err {err:+.3f} % covered "
          f"{bool(lo <= k1_true <= hi) if np.isfinite(k) else None}, k1_contact err "
          f"{errc:+.2f} % covered {bool(kcl <= k1_true <= kch) if np.isfinite(kc) else None}; "
          f"in the air {100 * truth['lifted_steady']:.0f} % steady, "
          f"{100 * truth['lifted_sweep']:.0f} % sweep\n  message: {row['message'][:200]}\n"
          f"  warnings: {row['warnings'][:700]}")


@pytest.fixture(scope="module")
def fine_logs(tmp_path_factory):
    """A linear and a lifting-off pass at 1 kHz, simulated in one batch."""
    single_threaded_blas()
    plans = [hb.LogPlan("linear", "paper", {}, 1.0, 1.0,
                        (hb.PassPlan(K1_LINEAR, 0.15, 264.0, 4.0, 4.0, unilateral=False),),
                        seed=11),
             hb.LogPlan("uplift", "paper", {}, 1.0, 1.0,
                        (hb.PassPlan(K1_UPLIFT, 0.15, 264.0, 4.0, 4.0),), seed=7)]
    recs, truths = hb.simulate_logs(plans)
    return tmp_path_factory.mktemp("clipped"), recs, [t[0] for t in truths]


@pytest.mark.slow
def test_a_linear_pass_clipped_at_one_sample_tops_is_not_lift_off(fine_logs):
    folder, recs, truths = fine_logs
    rec, truth = recs[0], truths[0]
    peak = _steady_peak(rec, truth)
    rail = float(np.float32(0.993 * peak))  # just below the steady peak
    clipped = _clipped(rec, rail)
    at_rail = np.abs(clipped.channels["drum_accel"].values) >= rail
    d = np.diff(np.r_[0, at_rail.astype(np.int8), 0])
    tops = np.flatnonzero(d == -1) - np.flatnonzero(d == 1)
    print(f"\nrail {rail:.2f} m/s^2 under a steady peak of {peak:.2f}: {tops.size} flat tops "
          f"of {tops.min()}-{tops.max()} samples ({np.mean(tops == 1):.0%} of one sample)")
    assert np.mean(tops <= 2) > 0.9
    write_mcap(folder / "linear_clipped.mcap", clipped)
    row = _analyze(folder / "linear_clipped.mcap")
    _report("(a) linear, clipped", row, truth, K1_LINEAR)
    assert truth["lifted_steady"] == truth["lifted_sweep"] == 0.0  # the truth: never in the air
    assert row["status"] != "loss_of_contact", row["message"]
    assert row["operating_mode"] == "continuous_contact"
    assert "sensor's rail" in row["warnings"]
    if np.isfinite(row["k1_n_per_m"]):
        assert row["k1_low_n_per_m"] <= K1_LINEAR <= row["k1_high_n_per_m"]
    else:
        assert row["status"] == "bad_data" and "clipped" in row["message"]


@pytest.mark.slow
def test_a_drum_that_lifts_off_and_clips_is_still_loss_of_contact(fine_logs):
    folder, recs, truths = fine_logs
    rec, truth = recs[1], truths[1]
    peak = _steady_peak(rec, truth)
    rail = float(np.float32(0.99 * peak))  # every steady cycle's top clipped
    write_mcap(folder / "uplift_clipped.mcap", _clipped(rec, rail))
    row = _analyze(folder / "uplift_clipped.mcap")
    _report("(b) lifting off, clipped", row, truth, K1_UPLIFT)
    assert truth["lifted_steady"] > 0.2  # the truth: the drum does leave the soil
    assert row["status"] == "loss_of_contact", row["message"]
    assert "sensor's rail" in row["warnings"]


@pytest.fixture(scope="module")
def coarse_row(tmp_path_factory):
    """A linear pass logged at 200 Hz, 40 Hz steady speed."""
    single_threaded_blas()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(hb, "RATE_HZ", 200.0)
        plan = hb.LogPlan("coarse", "paper", {}, 1.0, 1.0,
                          (hb.PassPlan(K1_COARSE, 0.15, 2 * np.pi * 40.0, 4.0, 4.0,
                                       unilateral=False),), seed=21)
        recs, truths = hb.simulate_logs([plan])
    path = tmp_path_factory.mktemp("coarse") / "coarse.mcap"
    write_mcap(path, recs[0])
    assert recs[0].channels["drum_accel"].rate_hz == 200.0
    return _analyze(path), truths[0][0]


@pytest.mark.slow
def test_200_hz_at_40_hz_names_the_folded_orders_and_does_not_judge_contact(coarse_row):
    row, truth = coarse_row
    _report("(c) 200 Hz logger, 40 Hz", row, truth, K1_COARSE)
    w = row["warnings"]
    # 2.5 and 3 at and above Nyquist; harmonic 3 at 120 Hz folds to 80 Hz, order 2
    assert "order(s) 2.5 (100.0 Hz) and 3 (120.0 Hz) not resolved" in w
    assert "order 2 (80.0 Hz) folded onto by harmonic(s) 3 (120.0 Hz)" in w
    assert "contact not judged" in w
    assert row["status"] != "loss_of_contact"
    if row["status"] == "ok":
        assert row["k1_low_n_per_m"] <= K1_COARSE <= row["k1_high_n_per_m"]

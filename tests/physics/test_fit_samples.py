"""Every sample log gets the statuses its truth sidecar implies, and the fitted
k1 of its ``ok`` passes meets the accuracy bar, through the whole chain: the
reader, the pass splitter, the tracker, the spectral stage and the fit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline import fit, io, segment, spectral, tracking
from pipeline.chain import single_threaded_blas
from pipeline.simulate.samples import SAMPLE_NAMES, generate


@pytest.fixture(scope="module", autouse=True)
def _one_blas_thread():
    # the batch's workers fit on one BLAS thread; a threaded BLAS spends more
    # time spinning than computing on these small matrices
    single_threaded_blas()


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    out = tmp_path_factory.mktemp("samples")
    paths = [p for p in generate(out) if p.suffix in (".mcap", ".csv")]
    results = {}
    for path in paths:
        truth = json.loads(path.with_name(path.stem + ".truth.json").read_text())
        rec = io.read(str(path))
        windows = segment.split_passes(rec)
        excitations = tracking.track_excitation(rec, windows)
        rows = []
        for w, ex in zip(windows, excitations, strict=True):
            orders = tracking.order_amplitudes(rec, w, ex)
            chassis = tracking.chassis_motion(orders, ex, rec.machine)
            curves = list(spectral.response_curves(w, ex, chassis))
            ind = spectral.indicators(orders, ex, w, rec.machine)
            r = fit.fit_pass(rec, w, segment.pass_quality(rec, w), ex, orders, chassis, ind,
                             curves)
            rows.append((w, r))
        # the file-level stage: stiffness tracks (and pulse k1) on the file's sweeps
        done, _ = fit.complete_tracks([r for _, r in rows], rec.machine,
                                      [w.run_up is None and w.run_down is None for w, _ in rows])
        results[path.stem] = (truth, [(w, r) for (w, _), r in zip(rows, done, strict=True)])
    return results


def _truth_pass(truth, window):
    """The simulated pass overlapping the window most."""
    def overlap(p):
        return min(p["t_end_s"], window.t_end_s) - max(p["t_start_s"], window.t_start_s)
    return max(truth["passes"], key=overlap)


def test_every_sample_was_analysed(analysed):
    assert set(analysed) == set(SAMPLE_NAMES)


@pytest.mark.parametrize("stem", SAMPLE_NAMES)
def test_statuses_match_the_truth(analysed, stem):
    truth, rows = analysed[stem]
    assert len(rows) == len(truth["passes"])
    for w, r in rows:
        tp = _truth_pass(truth, w)
        assert r.status == tp["expected_status"], (stem, w.index, r.message)
        if r.status == "model_misfit" and np.isfinite(r.row["k1_n_per_m"]):
            # contract v2: a misfit's k1 has an interval that covers both ends: here
            # the soil the run-up and the run-down met at their crossings
            assert r.message
            for k1_end in tp["k1_at_crossings_n_per_m"]:
                assert r.row["k1_low_n_per_m"] <= k1_end <= r.row["k1_high_n_per_m"], (
                    stem, w.index, k1_end)
        elif r.status != "ok":
            assert not np.isfinite(r.row["k1_n_per_m"]) and r.message
        if r.status == "loss_of_contact":
            # the message says when: near the simulated first lift-off
            first = tp["first_lift_off_s"]
            t_msg = float(r.message.split("t=")[1].split(" s")[0])
            assert abs(t_msg - first) < 0.5


def test_ok_passes_meet_the_accuracy_bar(analysed):
    errs, covered = [], []
    for truth, rows in analysed.values():
        for w, r in rows:
            if r.status != "ok":
                continue
            k1 = _truth_pass(truth, w)["k1_n_per_m"]
            errs.append(abs(r.row["k1_n_per_m"] / k1 - 1))
            covered.append(r.row["k1_low_n_per_m"] <= k1 <= r.row["k1_high_n_per_m"])
    print(f"\nsample logs: {len(errs)} ok passes, median |k1 error| "
          f"{100 * np.median(errs):.3f} %, worst {100 * np.max(errs):.3f} %, "
          f"covered {sum(covered)}/{len(covered)}")
    assert len(errs) >= 10
    assert np.median(errs) <= 0.003
    assert np.max(errs) <= 0.015
    assert np.mean(covered) >= 0.9


def test_compaction_curve_of_the_paper_run_rises_pass_by_pass(analysed):
    truth, rows = analysed["paper_compaction_run"]
    c = fit.compaction_curve([r for _, r in rows])
    k1_true = [_truth_pass(truth, w)["k1_n_per_m"] for w, _ in rows]
    assert list(c.pass_no) == [1, 2, 3, 4]
    expected_gain = 100 * (np.array(k1_true[1:]) / np.array(k1_true[:-1]) - 1)
    assert np.all(c.gain_low_pct[1:] <= expected_gain)
    assert np.all(expected_gain <= c.gain_high_pct[1:])
    assert not c.plateau and "still gaining" in c.message

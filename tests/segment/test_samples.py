"""Every sample log splits into the passes its ground-truth sidecar lists."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pipeline.segment import file_end_s, split_passes

SAMPLES = Path(__file__).resolve().parents[2] / "data_samples"
TOL_S = 0.5
SUB = (("run_up", "run_up_s"), ("steady", "steady_s"), ("run_down", "run_down_s"))


def _logs() -> list[Path]:
    if not SAMPLES.is_dir():
        return []
    return sorted(p for p in SAMPLES.iterdir()
                  if p.suffix in (".mcap", ".csv")
                  and p.with_name(p.stem + ".truth.json").is_file())


def _read(path: Path):
    io = pytest.importorskip("pipeline.io")
    truth_mod = pytest.importorskip("pipeline.io.truth")
    if not hasattr(io, "read"):
        pytest.skip("pipeline.io.read is not available")
    return io.read(path), truth_mod.read_truth(truth_mod.truth_path(path))


def _unmarked(truth: dict) -> dict:
    """The truth as a log without pass markers shows it: a pass marked inside its
    steady part spans its whole vibration, run-up and run-down included."""
    margin = truth["marker_margin_s"]
    passes = []
    for tp in truth["passes"]:
        if tp["marked_span"] == "steady":
            a, b = tp["vibration_s"]
            tp = {**tp, **tp["profile_s"], "t_start_s": a - margin, "t_end_s": b + margin}
        passes.append(tp)
    return {**truth, "passes": passes}


def _check(passes, truth, end_s, label):
    # A pass that a cut file never reached is not in the data.
    expected = [tp for tp in truth["passes"] if tp.get("vibration_s", [tp["t_start_s"]])[0] < end_s]
    assert len(passes) == len(expected), (label, [(p.t_start_s, p.t_end_s) for p in passes])
    for p, tp in zip(passes, expected, strict=True):
        where = f"{label} pass {p.index}"
        assert abs(p.t_start_s - tp["t_start_s"]) < TOL_S, where
        assert abs(p.t_end_s - min(tp["t_end_s"], end_s)) < TOL_S, where
        cut = bool(tp.get("incomplete", tp["t_end_s"] > end_s))
        assert p.incomplete == cut, where
        for attr, key in SUB:
            got, want = getattr(p, attr), tp[key]
            if want is None or want[0] >= end_s:
                assert got is None, (where, attr)
                continue
            want = [want[0], min(want[1], end_s)]
            if got is None:
                # Only the part the cut reached may go missing.
                assert cut and want[1] >= end_s - TOL_S, (where, attr)
                continue
            np.testing.assert_allclose(got, want, atol=TOL_S, err_msg=f"{where} {attr}")


@pytest.mark.skipif(not _logs(), reason="no sample logs with truth sidecars in data_samples/ "
                    "yet (make samples)")
@pytest.mark.parametrize("path", _logs(), ids=lambda p: p.name)
def test_sample_segments_like_its_truth(path):
    rec, truth = _read(path)
    end = file_end_s(rec)
    _check(split_passes(rec), truth, end, path.name)
    if rec.pass_markers and rec.speed is not None:
        # The same log without its markers: the speed alone must agree.
        _check(split_passes(dataclasses.replace(rec, pass_markers=[])), _unmarked(truth), end,
               f"{path.name} (speed only)")


@pytest.mark.skipif(not _logs(), reason="no sample logs with truth sidecars in data_samples/ "
                    "yet (make samples)")
@pytest.mark.parametrize("path", _logs(), ids=lambda p: p.name)
def test_sample_energy_only_finds_the_passes(path):
    rec, truth = _read(path)
    end = file_end_s(rec)
    rec = dataclasses.replace(rec, pass_markers=[], speed=None)
    truth = _unmarked(truth)
    passes = split_passes(rec)
    expected = [tp for tp in truth["passes"] if tp["vibration_s"][0] < end]
    assert [p.found_by for p in passes] == ["energy"] * len(expected)
    for p, tp in zip(passes, expected, strict=True):
        # Below the drum-soil resonance the drum acceleration grows like
        # omega^4, so the drum shows a run-up late: a looser tolerance.
        assert abs(p.t_start_s - tp["t_start_s"]) < 1.0, p
        assert abs(p.t_end_s - min(tp["t_end_s"], end)) < 1.0, p
        assert p.incomplete == bool(tp.get("incomplete", False)), p

"""A DAQ export too short to hold a pass is refused in words, not by a crash."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.chain import analyze_file
from pipeline.recording import Channel
from pipeline.segment.energy import rms_envelope

SAMPLES = Path(__file__).resolve().parents[2] / "data_samples"


@pytest.mark.parametrize("rows", [200, 400])
def test_short_csv_is_named_too_short(tmp_path, rows):
    path = tmp_path / f"short{rows}.csv"
    pd.read_csv(SAMPLES / "csv_export.csv", nrows=rows).to_csv(path, index=False)
    shutil.copy(SAMPLES / "csv_export.machine.toml", tmp_path / f"short{rows}.machine.toml")
    fr = analyze_file(str(path))
    assert fr.status == "read", fr.reason
    assert fr.passes == ()
    said = [w for w in fr.warnings if "too short to hold a pass" in w]
    assert len(said) == 1 and said[0].startswith(path.name), fr.warnings
    assert f"{rows / 1000:.2f} s" in said[0]


def test_rms_envelope_of_a_record_shorter_than_its_smoothing():
    # 0.2 s at 1 kHz: fewer blocks than the smoothing window holds
    t = np.arange(200) / 1000.0
    ch = Channel("drum_accel", 0.0, 1000.0, np.sin(2 * np.pi * 40 * t),
                 np.zeros(200, np.uint8))
    tb, rms = rms_envelope(ch)
    assert tb.shape == rms.shape and tb.size > 0
    # a 40 Hz sine of unit amplitude has an RMS of 1/sqrt(2)
    assert np.allclose(rms[np.isfinite(rms)], 1 / np.sqrt(2), rtol=0.05)

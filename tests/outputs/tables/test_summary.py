"""summary.json: strict JSON, per input sha256/status/passes/warnings/parameters."""

from __future__ import annotations

import json

import pytest

from pipeline import __version__
from pipeline.outputs.tables.summary import input_entry, summary_doc, write_summary
from pipeline.results.file import FileResult


def _strict(text: str):
    def bad(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=bad)


def test_summary_entries_and_totals(tmp_path, file_result):
    failed = FileResult(source="bad.mcap", path="logs/bad.mcap", sha256="cd" * 32,
                        status="failed", reason="bad.mcap: not an MCAP file")
    entries = [input_entry(file_result, "synthetic.rrd"), input_entry(failed, "bad.rrd")]
    write_summary(tmp_path, summary_doc(entries, run_time_s=1.5))
    doc = _strict((tmp_path / "summary.json").read_text())
    assert doc["pipeline_version"] == __version__
    first, second = doc["inputs"]
    assert first["sha256"] == "ab" * 32 and first["status"] == "read"
    assert first["pass_count"] == 2
    assert first["pass_status"] == {"not_identifiable": 1, "ok": 1}
    assert first["parameters"]["machine"]["m1_kg"] == 2000.0
    assert first["parameters"]["pickup_lag_s"] == pytest.approx(0.03)
    assert first["warnings"] == ["synthetic.mcap: drum_accel: 3 samples clipped",
                                 "synthetic.mcap: pass 2: no k1"]
    assert second["status"] == "failed" and "not an MCAP" in second["reason"]
    # one file each: none left out of a recording that was read
    assert doc["totals"] == {"inputs": 2, "read": 1, "failed": 1, "files": 2, "files_failed": 0,
                             "passes": 2, "pass_status": {"not_identifiable": 1, "ok": 1}}
    # every warning, and the unreadable input, also at the top level
    assert "synthetic.mcap: pass 2: no k1" in doc["warnings"]
    assert any("bad.mcap" in w and "not an MCAP" in w for w in doc["warnings"])
    assert doc["run"]["complete"] is True


def test_nan_becomes_null(file_result):
    import dataclasses

    fr = dataclasses.replace(file_result, pickup_lag_s=float("nan"))
    doc = summary_doc([input_entry(fr, "x.rrd")])
    _strict(json.dumps(doc, allow_nan=False))
    assert doc["inputs"][0]["parameters"]["pickup_lag_s"] is None

"""Why a resume record is not used: told, so the input is analysed again with a warning."""

from __future__ import annotations

import json

from pipeline.outputs import outdir, writer


def test_resume_tells_why_a_record_is_not_used(tmp_path, file_result):
    writer.finish_input(tmp_path, file_result, "synthetic", {"machine": None})
    sha = file_result.sha256
    assert outdir.resume_state(tmp_path, sha, {"machine": None})[1] is None
    rec, why = outdir.resume_state(tmp_path, sha, {"machine": "other.toml"})
    assert rec is None and "other options" in why
    done = tmp_path / ".done" / f"{sha}.json"
    doc = json.loads(done.read_text())
    done.write_text(json.dumps({**doc, "pipeline_version": "0.0.1"}))
    rec, why = outdir.resume_state(tmp_path, sha, {"machine": None})
    assert rec is None and "made by pipeline 0.0.1" in why
    assert outdir.resume_state(tmp_path, "cd" * 32, {"machine": None}) == (None, None)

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


def test_a_record_of_another_version_or_options_is_analysed_again_with_a_warning(
        tmp_path, file_result):
    from types import SimpleNamespace

    from pipeline import batch
    from pipeline.rotation import Unit

    writer.finish_input(tmp_path, file_result, "synthetic", {"machine": None})
    unit = Unit((file_result.path,), (file_result.sha256,))
    args = SimpleNamespace(resume=True)
    records, todo, stale = batch._resumed(args, tmp_path, [unit], {"machine": None})
    assert list(records) == [0] and todo == [] and stale == []
    records, todo, stale = batch._resumed(args, tmp_path, [unit], {"machine": "other.toml"})
    assert records == {} and todo == [(0, unit)]
    ((path, why),) = stale
    assert path == file_result.path and why.startswith("analysed again: its earlier result")
    assert "made with other options" in why
    done = tmp_path / ".done" / f"{file_result.sha256}.json"
    done.write_text(json.dumps({**json.loads(done.read_text()), "pipeline_version": "0.0.1"}))
    _, todo, stale = batch._resumed(args, tmp_path, [unit], {"machine": None})
    assert todo == [(0, unit)] and "made by pipeline 0.0.1" in stale[0][1]

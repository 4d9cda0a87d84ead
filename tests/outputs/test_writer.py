"""A run's outputs: per input .rrd and resume record, then tables, summary, report."""

from __future__ import annotations

import errno
import functools
import json
import os
import shutil

import pytest

from pipeline.io import atomic
from pipeline.outputs import writer
from pipeline.results.file import FileResult
from tests.outputs.rerun.test_rerun_log import run_bounded


def test_finish_input_and_run(tmp_path, file_result):
    failed = FileResult(source="bad.mcap", path="bad.mcap", sha256="cd" * 32,
                        status="failed", reason="bad.mcap: not an MCAP file")
    recs = [writer.finish_input(tmp_path, file_result, "synthetic", {"machine": None}),
            writer.finish_input(tmp_path, failed, "bad")]
    doc = writer.finish_run(tmp_path, recs, run_time_s=2.0, interrupted=True,
                            not_run=["late.mcap"])
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [".done", "bad.rrd", "k1_track.csv", "k1_track.parquet", "passes.csv",
                     "passes.parquet", "report.html", "site",
                     "summary.json", "synthetic.rrd"]
    # only the input that was read is recorded as finished: its record, and its
    # section and track points beside it
    sha = file_result.sha256
    assert sorted(p.name for p in (tmp_path / ".done").iterdir()) == [
        f"{sha}.json", f"{sha}.section.html", f"{sha}.track.npz"]
    assert doc["run"] == {"complete": False, "not_run": ["late.mcap"], "run_time_s": 2.0}
    assert json.loads((tmp_path / "summary.json").read_text())["totals"]["failed"] == 1


def test_rrd_beside_the_report_gives_the_same_files(tmp_path, file_result):
    here, beside = tmp_path / "here", tmp_path / "beside"
    here.mkdir()
    beside.mkdir()
    a = writer.finish_input(here, file_result, "synthetic", {"machine": None})
    b = writer.finish_input(beside, file_result, "synthetic", {"machine": None},
                            rrd_beside=True)
    assert a == b
    assert writer._rrd_complete(beside / "synthetic.rrd")
    assert sorted(p.name for p in beside.rglob("*")) == sorted(p.name for p in here.rglob("*"))
    assert writer.resumed(beside, file_result.sha256, {"machine": None}) is not None


def test_resume_needs_same_options_and_rrd(tmp_path, file_result):
    writer.finish_input(tmp_path, file_result, "synthetic", {"machine": None})
    sha = file_result.sha256
    assert writer.resumed(tmp_path, sha, {"machine": None}) is not None
    assert writer.resumed(tmp_path, sha, {"machine": "other.machine.toml"}) is None
    (tmp_path / "synthetic.rrd").unlink()
    assert writer.resumed(tmp_path, sha, {"machine": None}) is None


@pytest.mark.parametrize("part", ["section.html", "track.npz"])
def test_resume_needs_the_parts_beside_the_record(tmp_path, file_result, part):
    writer.finish_input(tmp_path, file_result, "synthetic", {"machine": None})
    sha = file_result.sha256
    (tmp_path / ".done" / f"{sha}.{part}").unlink()
    assert writer.resumed(tmp_path, sha, {"machine": None}) is None


def test_a_resumed_record_gives_the_files_of_the_run_that_made_it(tmp_path, file_result):
    here, again = tmp_path / "here", tmp_path / "again"
    here.mkdir()
    rec = writer.finish_input(here, file_result, "synthetic", {"machine": None})
    writer.finish_run(here, [rec], run_time_s=1.0)
    again.mkdir()
    for p in (here / ".done").iterdir():  # what --resume finds in the folder
        (again / ".done").mkdir(exist_ok=True)
        (again / ".done" / p.name).write_bytes(p.read_bytes())
    (again / "synthetic.rrd").write_bytes((here / "synthetic.rrd").read_bytes())
    shutil.copytree(here / "site", again / "site")  # the site's store
    resumed = writer.resumed(again, file_result.sha256, {"machine": None})
    assert resumed is not None
    writer.finish_run(again, [resumed], run_time_s=1.0)
    for name in ("report.html", "k1_track.csv", "k1_track.parquet", "passes.csv"):
        assert (again / name).read_bytes() == (here / name).read_bytes(), name


class FullDisk:
    """A real file on a disk with ``room`` bytes left: later writes fail with ``code``."""

    def __init__(self, fh, room: int, code: int):
        self.fh, self.room, self.code, self.n = fh, room, code, 0
        self.name = fh.name

    def write(self, data) -> int:
        if self.n + len(data) > self.room:
            self.fh.write(data[:self.room - self.n])  # what fitted stays in the temporary file
            self.n = self.room
            raise OSError(self.code, os.strerror(self.code))
        self.n += len(data)
        return self.fh.write(data)

    def __getattr__(self, name):
        return getattr(self.fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()


def _rrd_disk_full(monkeypatch, code: int, room: int = 100_000) -> None:
    """The output disk fills up part-way through writing any ``.rrd``."""
    real = open

    def fake_open(path, mode="r", *args, **kwargs):
        fh = real(path, mode, *args, **kwargs)
        return FullDisk(fh, room, code) if ".rrd." in os.fspath(path) and "w" in mode else fh

    monkeypatch.setattr(atomic, "open", fake_open, raising=False)


@pytest.mark.parametrize("beside", [False, True])
@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EFBIG, errno.EROFS])
def test_rrd_write_failure_is_one_output_error(tmp_path, file_result, monkeypatch, code,
                                               beside):
    """A full disk (or size limit, read-only disk) while the .rrd is written,
    here or in the process beside the report: an OutputError naming the .rrd
    with the system's reason, and no file left."""
    _rrd_disk_full(monkeypatch, code)
    err = run_bounded(functools.partial(writer.finish_input, rrd_beside=beside), tmp_path,
                      file_result, "synthetic")
    assert isinstance(err, writer.OutputError), err
    assert str(err) == f"cannot write {tmp_path / 'synthetic.rrd'}: {os.strerror(code)}"
    assert list(tmp_path.rglob("*")) == []  # no .rrd, no staging file, no record


def test_rrd_rewrite_failure_keeps_the_earlier_files(tmp_path, file_result, monkeypatch):
    writer.finish_input(tmp_path, file_result, "synthetic")
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    _rrd_disk_full(monkeypatch, errno.ENOSPC)
    err = run_bounded(writer.finish_input, tmp_path, file_result, "synthetic")
    assert isinstance(err, writer.OutputError) and "No space left on device" in str(err)
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before


def test_a_recording_cut_short_is_not_complete(tmp_path, file_result):
    """The completeness check reads Rerun's header and the end of its footer."""
    from pipeline.outputs.rerun.log import write_rrd
    from pipeline.outputs.writer import _rrd_complete

    whole = tmp_path / "whole.rrd"
    write_rrd(whole, file_result)
    assert _rrd_complete(whole)
    data = whole.read_bytes()
    for cut in (data[:-1], data[: len(data) // 2], data[:4], b""):
        part = tmp_path / "cut.rrd"
        part.write_bytes(cut)
        assert not _rrd_complete(part)
    assert not _rrd_complete(tmp_path / "missing.rrd")

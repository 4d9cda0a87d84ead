"""Things that are not files, two runs on one output folder, a log still being written."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pipeline.io as pio
from pipeline import discovery
from pipeline.chain import analyze_file
from pipeline.errors import InputError
from pipeline.io.mcap import reader as mcap_reading
from pipeline.outlock import out_dir_lock

from . import corpus as cp
from .checks import read_ok, warning

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "data_samples"


def _analyze(inputs: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pipeline", "analyze", str(inputs), "--out",
                             str(out), "--quiet"], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


# -- 3. things that are not regular files ---------------------------------------------------
@pytest.fixture
def odd_folder(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    cp.good_mcap(folder / "good.mcap")
    os.mkfifo(folder / "pipe.mcap")
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(folder / "sock.csv"))
    (folder / "dangling.mcap").symlink_to(folder / "gone.mcap")
    (folder / "loop").symlink_to(folder)  # a link round to its own folder: not followed
    (folder / "notes.txt").write_text("not a log")
    yield folder
    sock.close()


def test_paths_that_are_not_regular_files_are_named_not_opened(odd_folder):
    found = discovery.find_inputs([str(odd_folder)])
    assert [Path(p).name for p in found.files] == ["good.mcap"]
    reasons = {Path(p).name: why for p, why in found.skipped}
    assert set(reasons) == {"dangling.mcap", "pipe.mcap", "sock.csv"}
    assert "a named pipe" in reasons["pipe.mcap"] and "without opening" in reasons["pipe.mcap"]
    assert "a socket" in reasons["sock.csv"]
    assert "a link that leads nowhere" in reasons["dangling.mcap"]
    # named on the command line, the pipe is never opened either (no writer: it would block)
    fr = analyze_file(str(odd_folder / "pipe.mcap"))
    assert fr.status == "failed" and "pipe.mcap: not a regular file (a named pipe)" in fr.reason
    # nor by the reader itself, should one take the place of a log after it was found
    with pytest.raises(InputError, match="pipe.mcap: not a regular file"):
        mcap_reading.read(odd_folder / "pipe.mcap")


def test_summary_names_every_skipped_path_with_its_reason(odd_folder, tmp_path):
    proc = _analyze(odd_folder, tmp_path / "out")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 1, err  # some inputs could not be read
    doc = json.loads((tmp_path / "out" / "summary.json").read_text())
    by_name = {e["source"]: e for e in doc["inputs"]}
    assert by_name["good.mcap"]["status"] == "read"
    for name, kind in (("pipe.mcap", "a named pipe"), ("sock.csv", "a socket"),
                       ("dangling.mcap", "leads nowhere")):
        assert by_name[name]["status"] == "failed" and kind in by_name[name]["reason"]
        assert any(w.startswith(f"{name}: cannot be read") for w in doc["warnings"])
    assert not (tmp_path / "out" / "pipe.rrd").exists()


# -- two runs on one output folder ------------------------------------------------------------
def test_second_run_on_a_held_folder_refuses_with_the_lock_named(tmp_path):
    out = tmp_path / "out"
    with out_dir_lock(out):
        proc = _analyze(SAMPLES / "csv_export.csv", out)
        _, err = proc.communicate(timeout=300)
    assert proc.returncode == 3
    assert err.strip().splitlines() == [
        f"error: cannot write {out}: another analyze run (process {os.getpid()}) is writing "
        "to this folder; wait for it to end or choose another --out"]
    assert not (out / "summary.json").exists()


def test_two_runs_at_once_each_finish_whole_or_refuse(tmp_path):
    inputs = tmp_path / "in"
    inputs.mkdir()
    for name in ("csv_export.csv", "csv_export.machine.toml", "liftoff.mcap"):
        (inputs / name).write_bytes((SAMPLES / name).read_bytes())
    out = tmp_path / "out"
    runs = [_analyze(inputs, out), _analyze(inputs, out)]
    results = [(p.wait(timeout=600), p.communicate()[1]) for p in runs]
    assert any(code == 0 for code, _ in results), results
    for code, err in results:
        assert code in (0, 3), err
        if code == 3:
            assert "another analyze run" in err and "is writing to this folder" in err
    doc = json.loads((out / "summary.json").read_text())
    assert [e["source"] for e in doc["inputs"]] == ["csv_export.csv", "liftoff.mcap"]
    assert all(e["status"] == "read" for e in doc["inputs"])
    assert (out / "passes.csv").read_text().startswith("source,")
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


# -- a log still being written ----------------------------------------------------------------
def test_log_appended_while_it_is_read(bounded, tmp_path, monkeypatch):
    full = cp.good_mcap(tmp_path / "full.mcap").read_bytes()
    chunks = [o for o, _, _ in cp.record_offsets(full, cp.CHUNK)]
    cut = chunks[len(chunks) // 2] + 40  # inside a chunk: the logger is writing it
    path = tmp_path / "live.mcap"
    path.write_bytes(full[:cut])
    real = mcap_reading.collect

    def appended_meanwhile(fh, state, *rest):
        with open(path, "ab") as out:  # the logger writes on while the file is read
            out.write(full[cut:chunks[-1]])
        return real(fh, state, *rest)

    monkeypatch.setattr(mcap_reading, "collect", appended_meanwhile)
    rec = pio.read(path)
    monkeypatch.undo()
    w = warning(rec, None, "the file grew by", f"its first {cut} bytes are analyzed")
    assert w.t_s is not None
    warning(rec, None, f"data end early, at byte {chunks[len(chunks) // 2]}", "cut short")
    # every complete message before the cut, at its time
    ref = read_ok(bounded(pio.read, tmp_path / "full.mcap"), tmp_path / "full.mcap")
    for name, ch in rec.channels.items():
        ok = ch.flags == 0
        assert 0 < ok.sum() < len(ref.channels[name])
        assert np.array_equal(ch.values[ok], ref.channels[name].values[:len(ch)][ok])
    assert rec.complete_until_s is not None and rec.complete_until_s < ref.t_end_s
    # the sha256 is that of the bytes analyzed
    import hashlib
    assert rec.sha256 == hashlib.sha256(full[:cut]).hexdigest()

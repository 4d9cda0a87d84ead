"""Faults while writing: a killed batch, Ctrl-C, a full disk, an unwritable folder.

Each output is written to a hidden temporary file and renamed into place, so
whatever stops ``analyze`` leaves only whole files; ``--resume`` then finishes
the batch without redoing the inputs already finished.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from pipeline import batch
from pipeline.io import atomic
from pipeline.outlock import LOCK_NAME
from pipeline.outputs.files import _TEMP_NAME

from ..outputs.test_writer import FullDisk

REPO = Path(__file__).resolve().parents[2]
RERUN = Path(sys.executable).with_name("rerun")
SAMPLES = REPO / "data_samples"
OUTPUT_NAMES = {"passes.csv", "passes.parquet", "k1_track.csv", "k1_track.parquet", "summary.json",
                "report.html"}
TABLES = ("passes.csv", "passes.parquet")
SHA_JSON = re.compile(r"[0-9a-f]{64}\.json")
#: A record's parts beside it (written whole before it; a run killed between
#: them and the record leaves them for the next run to write again).
SHA_PART = re.compile(r"[0-9a-f]{64}\.(?:section\.html|track\.npz)")


def _cmd(inputs: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "pipeline", "analyze", str(inputs), "--out", str(out), *extra]


def _run(inputs: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(_cmd(inputs, out, *extra), cwd=REPO, capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """Four distinct logs (different sample files, so different sha256; the largest
    left out to keep the runs short)."""
    logs = sorted(SAMPLES.glob("*.mcap"), key=lambda p: p.stat().st_size)[:4]
    if len(logs) < 4:
        pytest.skip("data_samples holds too few logs")
    d = tmp_path_factory.mktemp("inputs")
    for p in logs:
        shutil.copy(p, d / p.name)
    return d


@pytest.fixture(scope="module")
def clean(inputs, tmp_path_factory):
    """A clean serial run: the tables every faulted run must end up with."""
    out = tmp_path_factory.mktemp("clean") / "out"
    t0 = time.monotonic()
    proc = _run(inputs, out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out, time.monotonic() - t0


def _check_only_whole_files(out: Path) -> list[Path]:
    """Every visible file is a complete output; returns the hidden temporaries left."""
    temps = []
    rrds = []
    for p in sorted(out.iterdir()):
        if p.name in (".done", LOCK_NAME):  # the run's lock stays (removing it would race)
            continue
        if p.name == "site" and p.is_dir():  # the site's store: whole Parquet files
            for q in sorted(p.rglob("*")):
                if q.is_file() and _TEMP_NAME.fullmatch(q.name):
                    temps.append(q)
                elif q.suffix == ".parquet":
                    pq.read_table(q)
            continue
        if _TEMP_NAME.fullmatch(p.name):
            temps.append(p)
            continue
        assert not p.name.startswith("."), p
        assert p.suffix == ".rrd" or p.name in OUTPUT_NAMES, p
        if p.suffix == ".rrd":
            rrds.append(p)
    if rrds:
        r = subprocess.run([str(RERUN), "rrd", "verify", *map(str, rrds)], capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    done = out / ".done"
    for p in sorted(done.iterdir()) if done.is_dir() else []:
        if _TEMP_NAME.fullmatch(p.name):
            temps.append(p)
            continue
        if SHA_PART.fullmatch(p.name):
            continue
        assert SHA_JSON.fullmatch(p.name), p
        doc = json.loads(p.read_text())
        assert doc["sha256"] == p.stem and (out / doc["rrd"]).is_file()
        assert all((done / doc[k]).is_file() for k in ("section_file", "track_file"))
    if (out / "passes.csv").exists():
        assert (out / "passes.csv").read_text().startswith("source,")
        pq.read_table(out / "passes.parquet")
        json.loads((out / "summary.json").read_text())
    return temps


def _finished(out: Path) -> dict[str, tuple[int, int]]:
    """sha256 -> (record mtime, its .rrd mtime) of the inputs a run finished."""
    done = out / ".done"
    res = {}
    for p in sorted(done.glob("*.json")) if done.is_dir() else []:
        rrd = out / json.loads(p.read_text())["rrd"]
        res[p.stem] = (p.stat().st_mtime_ns, rrd.stat().st_mtime_ns)
    return res


def test_sigkill_at_random_points_then_resume(inputs, clean, tmp_path):
    ref, t_clean_s = clean
    rng = random.Random(20261214)
    # delays spread over the whole run (start-up, analysis, writing, the end)
    fractions = [0.2, 0.55, 0.9]
    delays = [t_clean_s * (f + rng.uniform(-0.1, 0.1)) for f in fractions]
    stages = set()
    for k, delay in enumerate(delays):
        out = tmp_path / f"kill{k}"
        proc = subprocess.Popen(_cmd(inputs, out, "--quiet"), cwd=REPO, start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        if not out.is_dir():
            stages.add("before any output")
            continue
        temps = _check_only_whole_files(out)
        before = _finished(out)
        stages.add(len(before))
        res = _run(inputs, out, "--resume", "--quiet")
        assert res.returncode == 0, res.stderr
        for name in TABLES:
            assert (out / name).read_bytes() == (ref / name).read_bytes(), (delay, name)
        after = _finished(out)
        # the finished inputs were not redone: record and recording untouched
        assert {s: after[s] for s in before} == before, delay
        assert len(after) == len(list(inputs.glob("*.mcap")))
        assert not any(p.exists() for p in temps)
    # the kills did land at different points of the batch
    assert len(stages) >= 2, stages


def _interrupted_run(inputs: Path, out: Path) -> subprocess.CompletedProcess:
    # a job started in the background may inherit SIGINT ignored; a user's Ctrl-C is not
    proc = subprocess.Popen(_cmd(inputs, out), cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / ".done").is_dir() and list((out / ".done").glob("*.json")):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, "", err)


def test_sigint_summary_lists_what_finished(inputs, clean, tmp_path):
    ref, _ = clean
    out = tmp_path / "int"
    proc = _interrupted_run(inputs, out)
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr
    doc = json.loads((out / "summary.json").read_text())
    finished = {e["sha256"] for e in doc["inputs"]}
    # the summary lists exactly the inputs whose outputs were written, the rest as not run
    assert finished == set(_finished(out))
    names = {p.name for p in inputs.glob("*.mcap")}
    assert {e["source"] for e in doc["inputs"]} | set(doc["run"]["not_run"]) == names
    assert doc["run"]["complete"] is False and doc["run"]["not_run"]
    lines = proc.stderr.strip().splitlines()
    assert any(ln.startswith(f"interrupted: {len(finished)} of {len(names)} inputs read")
               for ln in lines), proc.stderr
    assert any(ln.startswith("not run: ") and all(n in ln for n in doc["run"]["not_run"])
               for ln in lines), proc.stderr
    with open(out / "passes.csv") as fh:
        sources = {ln.split(",", 1)[0] for ln in list(fh)[1:]}
    assert sources <= {e["source"] for e in doc["inputs"]}
    assert _check_only_whole_files(out) == []
    res = _run(inputs, out, "--resume", "--quiet")
    assert res.returncode == 0, res.stderr
    for name in TABLES:
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name


def test_output_path_that_is_a_file(inputs, tmp_path):
    target = tmp_path / "results"
    target.write_text("not a folder\n")
    proc = _run(inputs / "low_speed.mcap", target, "--quiet")
    assert proc.returncode == batch.EXIT_WRITE_FAILED
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"error: cannot write {target}: "), proc.stderr
    assert target.read_text() == "not a folder\n"


def _args(paths, out, **kw) -> argparse.Namespace:
    return argparse.Namespace(paths=[str(p) for p in paths], out=str(out), machine=None,
                              workers=1, scheduler=None, quiet=True, resume=False, **kw)


def _snapshot(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def two_logs(inputs) -> list[Path]:
    return [inputs / "low_speed.mcap", inputs / "liftoff.mcap"]


@pytest.fixture(scope="module")
def previous(two_logs, tmp_path_factory) -> Path:
    """A complete earlier run over the same two logs."""
    out = tmp_path_factory.mktemp("previous") / "out"
    assert batch.run_analyze(_args(two_logs, out)) == 0
    return out


@pytest.mark.parametrize("nth", [2, 3, 5, 7, 8])
def test_full_disk_partway(two_logs, previous, tmp_path, monkeypatch, capsys, nth):
    """The ``nth`` atomic write finds the disk full after writing half its file."""
    out = tmp_path / "out"
    shutil.copytree(previous, out)
    before = _snapshot(out)
    calls: list[str] = []
    real = os.replace
    failed: list[str] = []

    def full_disk(src, dst):
        calls.append(os.fspath(dst))
        if len(calls) == nth:
            size = os.path.getsize(src)
            os.truncate(src, size // 2)  # the disk filled up mid-file
            failed.append(os.fspath(dst))
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), os.fspath(src))
        real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", full_disk)
    code = batch.run_analyze(_args(two_logs, out))
    err = capsys.readouterr().err
    assert failed, f"only {len(calls)} writes"
    assert code == batch.EXIT_WRITE_FAILED
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("error: cannot write "), err
    assert "No space left on device" in lines[0]
    # the message names the output the user knows, never a hidden temporary file
    named = lines[0].removeprefix("error: cannot write ").split(": ")[0]
    # (an output of the folder, the site's store below it included)
    assert (Path(named).parent in (out, out / ".done") or out / "site" in Path(named).parents) \
        and not Path(named).name.startswith(".")
    assert _check_only_whole_files(out) == []
    after = _snapshot(out)
    assert set(after) == set(before)
    # the file that could not be written is as it was
    rel = str(Path(named).relative_to(out))
    assert after[rel] == before[rel]


def _file_size_limit(limit_bytes: int):
    """For the child: files may not grow beyond ``limit_bytes`` (the kernel then fails the
    write with EFBIG, SIGXFSZ ignored so the process is not killed), as on a full disk."""

    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return apply


@pytest.mark.parametrize("limit_bytes", [0, 1 << 20], ids=["at_once", "part_way"])
def test_rrd_beyond_the_file_size_limit(tmp_path, limit_bytes):
    """A real write failure from the kernel while the .rrd is written: exit 3, one line
    naming the .rrd with the system's reason, nothing left, no hang."""
    out = tmp_path / "out"
    log = SAMPLES / "low_speed.mcap"  # its .rrd is about 2.5 MB, beyond both limits
    proc = subprocess.run(_cmd(log, out, "--quiet"), cwd=REPO, capture_output=True, text=True,
                          timeout=120, preexec_fn=_file_size_limit(limit_bytes))
    assert proc.returncode == batch.EXIT_WRITE_FAILED, proc.stderr
    # one line: no traceback and no log lines of the Rerun SDK
    assert proc.stderr.splitlines() == [
        f"error: cannot write {out / 'low_speed.rrd'}: {os.strerror(errno.EFBIG)}"], proc.stderr
    # no .rrd, staging file or record (the run's lock is no output)
    assert out.is_dir() and [p for p in out.rglob("*") if p.name != LOCK_NAME] == []


def test_full_disk_while_writing_the_rrd(two_logs, previous, tmp_path, monkeypatch, capsys):
    """The disk fills up in the middle of the first .rrd's bytes (a rerun over an earlier
    run's outputs): exit 3, one line naming the .rrd, every earlier file as it was."""
    out = tmp_path / "out"
    shutil.copytree(previous, out)
    before = _snapshot(out)
    real = open

    def fake_open(path, mode="r", *args, **kwargs):
        fh = real(path, mode, *args, **kwargs)
        return FullDisk(fh, 300_000, errno.ENOSPC) if ".rrd." in os.fspath(path) and "w" in mode else fh

    monkeypatch.setattr(atomic, "open", fake_open, raising=False)
    result: list[int] = []
    worker = threading.Thread(target=lambda: result.append(batch.run_analyze(_args(two_logs, out))),
                              daemon=True)
    worker.start()
    worker.join(120)
    assert not worker.is_alive(), "analyze did not finish within 120 s (a hang)"
    err = capsys.readouterr().err
    assert result == [batch.EXIT_WRITE_FAILED], err
    assert err.splitlines() == [
        f"error: cannot write {out / 'low_speed.rrd'}: No space left on device"], err
    assert _check_only_whole_files(out) == []
    assert _snapshot(out) == before


def test_unwritable_folder(two_logs, tmp_path, monkeypatch, capsys):
    out = tmp_path / "ro"
    out.mkdir()
    (out / "keep.txt").write_text("mine\n")
    if os.geteuid() != 0:
        out.chmod(0o555)  # a real read-only folder
    else:  # root writes anywhere: the folder refuses new files as a read-only one does

        def refuse(*a, **kw):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES),
                                  str(out / ".x.tmp"))

        monkeypatch.setattr(atomic.tempfile, "mkstemp", refuse)
    try:
        code = batch.run_analyze(_args(two_logs, out))
    finally:
        out.chmod(0o755)
    err = capsys.readouterr().err
    assert code == batch.EXIT_WRITE_FAILED
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: cannot write {out}"), err
    assert "not writable" in lines[0] or "Permission denied" in lines[0]
    # (root may still make the lock file, which is no output)
    assert sorted(p.name for p in out.iterdir() if p.name != LOCK_NAME) == ["keep.txt"]


def test_rerun_removes_only_its_own_temporaries(two_logs, previous, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(previous, out)
    left = [out / ".low_speed.rrd.ab12cd34.tmp", out / "..liftoff.rrd.x1y2z3w4.tmp.q1w2e3r4.tmp",
            out / ".done" / f".{'ab' * 32}.json.zz99yy88.tmp", out / ".passes.csv.a_b_c_d_.tmp"]
    mine = [out / ".notes.tmp", out / "draft.rrd.ab12cd34.tmp"]
    for p in left + mine:
        p.write_bytes(b"half")
    assert batch.run_analyze(_args(two_logs, out)) == 0
    assert not any(p.exists() for p in left)
    assert all(p.exists() for p in mine)

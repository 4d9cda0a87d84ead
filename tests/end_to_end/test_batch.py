"""The per-file task and input discovery, in process."""

from __future__ import annotations

import os
import pickle
import signal
import types

import pytest

from pipeline import batch, chain, outputs
from pipeline.errors import PipelineError
from tests.end_to_end.conftest import log_files


def test_find_inputs_sorted_recursive_and_filtered(tmp_path):
    (tmp_path / "b").mkdir()
    (tmp_path / ".hidden").mkdir()
    for name in ("b/z.mcap", "a.csv", "a.machine.toml", "a.truth.json", "notes.txt",
                 ".hidden/x.mcap", "b/y.MCAP"):
        (tmp_path / name).write_bytes(b"x")
    found = batch.find_inputs([str(tmp_path), str(tmp_path / "a.csv")])
    assert [p.replace(str(tmp_path) + "/", "") for p in found] == ["a.csv", "b/y.MCAP",
                                                                    "b/z.mcap"]
    # a file named on the command line is taken whatever its suffix
    assert batch.find_inputs([str(tmp_path / "notes.txt")]) == [str(tmp_path / "notes.txt")]
    with pytest.raises(PipelineError, match="no such file"):
        batch.find_inputs([str(tmp_path / "missing.mcap")])


def test_unreadable_input_is_a_failed_result_not_an_exception(tmp_path):
    p = tmp_path / "empty.mcap"
    p.write_bytes(b"")
    fr = chain.analyze_file(str(p))
    assert fr.status == "failed" and fr.reason and "empty.mcap" in fr.reason
    assert fr.sha256 == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    missing = chain.analyze_file(str(tmp_path / "gone.mcap"))
    assert missing.status == "failed" and missing.sha256 == ""


def test_a_stage_failing_on_one_pass_does_not_sink_the_file(monkeypatch, samples_dir):
    from pipeline import spectral

    log = min(log_files(samples_dir), key=lambda p: p.stat().st_size)
    real = spectral.response_curves
    calls = []

    def flaky(window, excitation, chassis):
        calls.append(window.index)
        if window.index == 1:
            raise ZeroDivisionError("boom")
        return real(window, excitation, chassis)

    monkeypatch.setattr(spectral, "response_curves", flaky)
    fr = chain.analyze_file(str(log))
    assert fr.status == "read" and calls
    first = fr.passes[0].result
    assert first.status == "not_identifiable"
    assert first.message == "analysis failed: ZeroDivisionError: boom"
    assert all(isinstance(v, float) for k, v in first.row.items() if k.startswith("k1"))
    assert any("ZeroDivisionError: boom" in w and "Traceback" in w for w in fr.warnings)
    # the result crosses process boundaries (local pool, Dask)
    back = pickle.loads(pickle.dumps(fr))
    assert back.sha256 == fr.sha256 and len(back.passes) == len(fr.passes)


def test_ctrl_c_dropped_in_a_gc_callback_still_stops_the_run(tmp_path, capfd, monkeypatch):
    """A KeyboardInterrupt that lands in a ``__del__`` is printed and dropped by
    Python; the run must still stop at the next input, report the interrupt,
    and print no traceback for it."""
    written = []

    class Writer:
        @staticmethod
        def finish_input(out_dir, fr, stem, options, rrd_beside=False):
            written.append(stem)
            return {"entry": {}, "rows": []}

    class Say:
        def finished(self, *args):
            pass

        def close(self):
            pass

    class Finalizer:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)  # delivered inside this callback

    def results():
        for i in range(3):
            if i == 1:
                Finalizer()  # collected at once: the Ctrl-C lands in its __del__
            yield i, types.SimpleNamespace(passes=())

    monkeypatch.setattr(outputs, "writer", Writer)  # batch reaches it through the package
    # Ctrl-C raising, as in a command started from a shell (another test may have
    # left a handler of its own)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with batch._ctrl_c() as ctrl_c:
            interrupted, write_error = batch._finish_inputs(
                results(), {}, Say(), tmp_path, ["a", "b", "c"], {}, ["a", "b", "c"], False,
                ctrl_c)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert interrupted and write_error is None
    assert written == ["a"]  # input 1 analysed but not written, input 2 never reached
    assert "Traceback" not in capfd.readouterr().err


def test_ctrl_c_held_while_files_are_written():
    """A Ctrl-C while an input's files are written lands after them: the block
    runs to its end, then the run is interrupted; outside the block it raises
    where it lands."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    steps = []
    try:
        with batch._ctrl_c() as ctrl_c:
            with pytest.raises(KeyboardInterrupt):
                with ctrl_c.held():
                    os.kill(os.getpid(), signal.SIGINT)
                    steps.append("rrd")
                    steps.append("record")
            assert steps == ["rrd", "record"] and ctrl_c.seen
            with pytest.raises(KeyboardInterrupt):
                os.kill(os.getpid(), signal.SIGINT)
                steps.append("not reached")
    finally:
        signal.signal(signal.SIGINT, previous)
    assert steps == ["rrd", "record"]

"""What analyze prints: a line per input, the end-of-run table, progress without a terminal."""

from __future__ import annotations

import io

from pipeline.outputs import terminal
from pipeline.outputs.tables.summary import input_entry, summary_doc
from pipeline.results.file import FileResult


def _entries(file_result):
    failed = FileResult(source="bad.mcap", path="logs/bad.mcap", sha256="cd" * 32,
                        status="failed", reason="bad.mcap: not an MCAP file")
    return input_entry(file_result, "synthetic.rrd"), input_entry(failed, "bad.rrd")


def test_input_line_counts_statuses_and_names_the_worst_warning(file_result):
    read, failed = _entries(file_result)
    line = terminal.input_line(1, 2, read)
    # synthetic: pass 1 ok, pass 2 not identifiable with a warning on it
    assert line.startswith("[1/2] synthetic.mcap: 2 passes: 1 ok, 1 not_identifiable; ")
    assert "2 warnings, worst: pass 2: no k1" in line  # the clipping, and the pass
    assert terminal.input_line(2, 2, failed) == (
        "[2/2] bad.mcap: cannot be read: bad.mcap: not an MCAP file")


def test_a_warning_on_a_pass_outranks_a_data_warning():
    entry = {"source": "a.mcap", "status": "read", "pass_count": 1, "pass_status": {"ok": 1},
             "warnings": ["a.mcap: drum_accel: 2 NaN samples masked",
                          "a.mcap: pass 1: the drum would lift off"]}
    assert terminal.worst_warning(entry) == "pass 1: the drum would lift off"
    long = {**entry, "warnings": ["a.mcap: pass 1: the model's force (62.2 kN) exceeds the "
                                  "static load (45.8 kN): " + "the drum would lift off, " * 20
                                  + "so lower the amplitude. Seen in 3 cycles."]}
    shown = terminal.worst_warning(long)
    # the whole first sentence, however long, never cut inside it
    assert shown == ("pass 1: the model's force (62.2 kN) exceeds the static load (45.8 kN): "
                     + "the drum would lift off, " * 20 + "so lower the amplitude."
                     " (the rest in the report)")


#: power_loss.mcap's one warning, as the reader words it.
POWER_LOSS = ("power_loss.mcap: at 2026-06-01T13:00:34.400000Z (t=34.400 s): data end early, "
              "at byte 565467 of 579482 (record at byte 565467 declares 28021 bytes, only "
              "14006 left; file cut short?): every complete message before kept; data "
              "complete until t=34.400 s")


def test_the_worst_warning_is_its_whole_first_sentence():
    entry = {"source": "power_loss.mcap", "status": "read", "pass_count": 2,
             "pass_status": {"ok": 1, "incomplete": 1}, "warnings": [POWER_LOSS]}
    line = terminal.input_line(7, 9, entry)
    # not cut to the time only: what happened and until when
    assert line.endswith("worst: " + POWER_LOSS.removeprefix("power_loss.mcap: "))
    assert "(the rest in the report)" not in line
    assert terminal.first_sentence("k1 is 9.5 MN/m. Roll again.") == (
        "k1 is 9.5 MN/m. (the rest in the report)")
    assert terminal.first_sentence("t=34.400 s: cut (file cut short?): kept") == (
        "t=34.400 s: cut (file cut short?): kept")


def test_run_lines_give_the_status_table_warnings_and_report_path(file_result, tmp_path):
    doc = summary_doc(list(_entries(file_result)))
    lines = terminal.run_lines(doc, tmp_path, n_inputs=2)
    assert lines[0] == "1 of 2 inputs read, 1 failed, 2 passes:"
    table = {ln.split()[0]: int(ln.split()[1]) for ln in lines[1:3]}
    assert table == {"ok": 1, "not_identifiable": 1}
    n = len(doc["warnings"])
    assert any(ln.startswith(f"{n} warnings: read them under 'What needs attention' in "
                             f"{tmp_path / 'report.html'}") for ln in lines)
    assert lines[-1] == f"report: {tmp_path / 'report.html'}"
    interrupted = terminal.run_lines(doc, tmp_path, n_inputs=3, interrupted=True)
    assert interrupted[0].startswith("interrupted: 1 of 3 inputs read")


def test_progress_without_a_terminal_is_one_flushed_line_per_input(file_result, monkeypatch,
                                                                   tmp_path):
    err = io.StringIO()  # not a terminal: no bar
    monkeypatch.setattr(terminal.sys, "stderr", err)
    read, failed = _entries(file_result)
    say = terminal.Progress(2, tmp_path, quiet=False, workers=1)
    say.start(["synthetic.mcap", "bad.mcap"], n_resumed=0)
    say.finished(read, "synthetic.mcap", 2)
    say.finished(failed, "bad.mcap", 2)
    say.close()
    lines = err.getvalue().splitlines()
    assert lines[0].startswith(f"analyzing 2 of 2 inputs into {tmp_path}")
    assert lines[1].startswith("[1/2] synthetic.mcap: ") and lines[2].startswith("[2/2] bad.mcap")
    quiet = io.StringIO()
    monkeypatch.setattr(terminal.sys, "stderr", quiet)
    q = terminal.Progress(1, tmp_path, quiet=True, workers=1)
    q.start(["a"], 0)
    q.finished(read, "a", 1)
    q.end(summary_doc([read]), 0, False, [])
    assert quiet.getvalue() == ""

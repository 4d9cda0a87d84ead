"""The CSV and machine-file half of the bad-input corpus, and ``machine_id`` never
used as a path. Same rule as the MCAP corpus: a Recording with warnings naming
file, column/channel and time and the rest intact, or a project error naming the
file; never another exception, never a hang."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import pipeline.io as pio
from pipeline.io.csv.writer import HEADER, write_csv
from pipeline.io.machine_file import machine_toml_text
from pipeline.model import Machine
from pipeline.recording import ACCEL_CHANNELS, CSV_COLUMNS, FLAG_NAN

from . import corpus as cp
from .checks import read_error, read_ok, warning

DRUM, FRONT, REAR = ACCEL_CHANNELS


@pytest.fixture(scope="module")
def reference():
    return cp.synthetic(duration_s=1.0)


@pytest.fixture(scope="module")
def good_text(reference, tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("csv") / "good.csv"
    write_csv(path, reference, machine_file=False)
    return path.read_text()


def write(folder: Path, name: str, text: str | bytes, machine: bool = True) -> Path:
    path = folder / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    if machine:
        (folder / (path.stem + ".machine.toml")).write_text(machine_toml_text(Machine.paper()))
    return path


def assert_channels_equal(rec, reference, names=ACCEL_CHANNELS):
    for name in names:
        got, want = rec.channels[name], reference.channels[name]
        assert len(got) == len(want), name
        assert got.rate_hz == want.rate_hz, name
        assert np.array_equal(got.values, want.values), name
        assert not got.flags.any(), name


def drop_column(text: str, column: str) -> str:
    rows = [r.split(",") for r in text.splitlines()]
    j = rows[0].index(column)
    return "\n".join(",".join(r[:j] + r[j + 1:]) for r in rows) + "\n"


# -- layout and encoding -------------------------------------------------------------------
def test_bom_and_windows_line_ends(bounded, tmp_path, good_text, reference):
    for name, data in (("bom.csv", b"\xef\xbb\xbf" + good_text.encode()),
                       ("crlf.csv", good_text.replace("\n", "\r\n").encode()),
                       ("both.csv", b"\xef\xbb\xbf" + good_text.replace("\n", "\r\n").encode())):
        path = write(tmp_path, name, data)
        rec = read_ok(bounded(pio.read, path), path)
        assert_channels_equal(rec, reference)
        assert rec.speed.t_s.size == reference.speed.t_s.size
        assert not rec.warnings, [str(w) for w in rec.warnings]


@pytest.mark.parametrize("content", [b"", b"\xef\xbb\xbf", b"\n\n\n", b"\x00\xff" * 100],
                         ids=["empty", "bom-only", "blank-lines", "binary"])
def test_not_a_csv(bounded, tmp_path, content):
    path = write(tmp_path, "log.csv", content)
    read_error(bounded(pio.read, path), path, "unknown log format")


def test_header_only(bounded, tmp_path):
    path = write(tmp_path, "head.csv", ",".join(HEADER) + "\n")
    read_error(bounded(pio.read, path), path, "time_s")


def test_no_time_column(bounded, tmp_path, good_text):
    path = write(tmp_path, "notime.csv", drop_column(good_text, "time_s"))
    # A .csv table of numbers without time_s is a CSV the reader refuses in its
    # own words: the header it found and the delimiter it guessed.
    read_error(bounded(pio.read, path), path, "no 'time_s' column (header: drum_accel_mps2,")
    read_error(bounded(pio.read, path), path, "delimiter ',' guessed")


def test_no_accelerometer_column(bounded, tmp_path, good_text):
    text = good_text
    for c in CSV_COLUMNS.values():
        text = drop_column(text, c)
    path = write(tmp_path, "noacc.csv", text)
    read_error(bounded(pio.read, path), path, "no accelerometer column")


@pytest.mark.parametrize("missing", [[DRUM], [FRONT, REAR], ["rpm"]],
                         ids=["no-drum", "no-frames", "no-rpm"])
def test_missing_columns(bounded, tmp_path, good_text, reference, missing):
    text = good_text
    for name in missing:
        text = drop_column(text, "vibrator_rpm" if name == "rpm" else CSV_COLUMNS[name])
    path = write(tmp_path, "missing.csv", text)
    rec = read_ok(bounded(pio.read, path), path)
    for name in missing:
        channel = "vibrator_rpm" if name == "rpm" else name
        warning(rec, channel, "missing channel", timed=False)
    kept = [c for c in ACCEL_CHANNELS if c not in missing]
    assert sorted(rec.channels) == sorted(kept)
    assert_channels_equal(rec, reference, kept)
    assert (rec.speed is None) == ("rpm" in missing)


def test_rows_with_extra_fields(bounded, tmp_path, good_text, reference):
    # Found by fuzzing: more fields than the header made pandas index rows by tuples.
    rows = good_text.splitlines()
    rows[20] += ",7,8"
    path = write(tmp_path, "extra.csv", "\n".join(rows) + "\n")
    rec = read_ok(bounded(pio.read, path), path)
    assert_channels_equal(rec, reference)


# -- values --------------------------------------------------------------------------------
def test_text_in_number_columns(bounded, tmp_path, good_text, reference):
    rows = [r.split(",") for r in good_text.splitlines()]
    rows[101][1] = "n/a!"  # drum, data row 100 (t = 0.1 s)
    rows[301][2] = "0x1F"  # front, t = 0.3 s
    rows[501][4] = "fast"  # rpm, t = 0.5 s
    path = write(tmp_path, "text.csv", "\n".join(",".join(r) for r in rows) + "\n")
    rec = read_ok(bounded(pio.read, path), path)
    w = warning(rec, "drum_accel_mps2", "not a number", "'n/a!'")
    assert w.t_s == pytest.approx(0.1)
    assert warning(rec, "frame_front_accel_mps2", "'0x1F'").t_s == pytest.approx(0.3)
    assert warning(rec, "vibrator_rpm", "'fast'").t_s == pytest.approx(0.5)
    drum = rec.channels[DRUM]
    assert drum.flags[100] == FLAG_NAN and np.count_nonzero(drum.flags) == 1
    ok = drum.flags == 0
    assert np.array_equal(drum.values[ok], reference.channels[DRUM].values[ok])
    assert_channels_equal(rec, reference, [REAR])
    assert rec.speed.t_s.size == reference.speed.t_s.size - 1


def test_unsorted_time(bounded, tmp_path, good_text, reference):
    head, *rows = good_text.splitlines()
    rows[200:210] = rows[200:210][::-1]
    rows[500], rows[700] = rows[700], rows[500]
    path = write(tmp_path, "unsorted.csv", "\n".join([head, *rows]) + "\n")
    rec = read_ok(bounded(pio.read, path), path)
    w = warning(rec, "time_s", "out of time order", "placed by time_s")
    assert w.t_s == pytest.approx(0.208)  # first row earlier than the one before
    assert_channels_equal(rec, reference)  # put back in place


def test_repeated_and_missing_rows(bounded, tmp_path, good_text, reference):
    head, *rows = good_text.splitlines()
    rows = rows[:300] + [rows[299]] + rows[300:600] + rows[650:]
    path = write(tmp_path, "gaps.csv", "\n".join([head, *rows]) + "\n")
    rec = read_ok(bounded(pio.read, path), path)
    assert warning(rec, "time_s", "repeated row").t_s == pytest.approx(0.299)
    assert warning(rec, "time_s", "50 missing row(s)").t_s == pytest.approx(0.6)
    drum = rec.channels[DRUM]
    assert len(drum) == len(reference.channels[DRUM])
    ok = drum.flags == 0
    assert not ok[600:650].any() and ok.sum() == len(drum) - 50
    assert np.array_equal(drum.values[ok], reference.channels[DRUM].values[ok])


@pytest.mark.parametrize("cell", ["abc", "", "1e999", "nan"], ids=["text", "blank", "inf",
                                                                   "nan"])
def test_bad_time_cells(bounded, tmp_path, good_text, reference, cell):
    rows = [r.split(",") for r in good_text.splitlines()]
    rows[401][0] = cell
    path = write(tmp_path, "badtime.csv", "\n".join(",".join(r) for r in rows) + "\n")
    rec = read_ok(bounded(pio.read, path), path)
    warning(rec, "time_s", "row(s) without a valid time_s dropped", timed=False)
    drum = rec.channels[DRUM]
    assert len(drum) == len(reference.channels[DRUM]) and not drum.flags[:400].any()
    ok = drum.flags == 0
    assert ok.sum() == len(drum) - 1
    assert np.array_equal(drum.values[ok], reference.channels[DRUM].values[ok])


def test_time_that_does_not_advance(bounded, tmp_path):
    text = ",".join(HEADER) + "\n" + "0.5,1,2,3,\n" * 50
    path = write(tmp_path, "stuck.csv", text)
    read_error(bounded(pio.read, path), path, "time_s", "does not advance")


def test_time_jumping_far(bounded, tmp_path, good_text):
    rows = [r.split(",") for r in good_text.splitlines()]
    rows[-1][0] = "1e12"
    path = write(tmp_path, "jump.csv", "\n".join(",".join(r) for r in rows) + "\n")
    read_error(bounded(pio.read, path), path, "time_s", "jumps by", "t=0.998")


# -- machine files -------------------------------------------------------------------------
TOML_BROKEN = {
    "unclosed-table": "[machine\nm1_kg = 2000\n",
    "no-value": "[machine]\nm1_kg =\n",
    "bad-string": '[machine]\nmachine_id = "roller\n',
    "duplicate-key": "[machine]\nm1_kg = 1\nm1_kg = 2\n",
    "not-utf8": b"[machine]\nmachine_id = \"\xff\xfe\"\n",
}


@pytest.mark.parametrize("case", sorted(TOML_BROKEN))
def test_machine_toml_syntax_errors(bounded, tmp_path, good_text, case):
    path = write(tmp_path, "log.csv", good_text, machine=False)
    toml = tmp_path / "log.machine.toml"
    body = TOML_BROKEN[case]
    toml.write_bytes(body if isinstance(body, bytes) else body.encode())
    words = ("not UTF-8",) if case == "not-utf8" else ("TOML syntax error", "line")
    # Beside the log, and named on the command line: both name the machine file.
    for machine_file in (None, str(toml)):
        out = bounded(pio.read, path, machine_file=machine_file)
        assert out.project_error and toml.name in out.error_text, out.error_text
        for w in words:
            assert w in out.error_text, out.error_text


@pytest.mark.parametrize("table, key", [("[machine]\nm1_kg = \"heavy\"\n", "m1_kg"),
                                         ("[roller]\nm1_kg = 2000\n", "machine"),
                                         ("[machine]\nm1_kg = -2000\n", "m1_kg")])
def test_machine_toml_bad_values(bounded, tmp_path, good_text, table, key):
    text = machine_toml_text(Machine.paper())
    body = table if "roller" in table else text.replace(
        next(line for line in text.splitlines() if line.startswith("m1_kg")),
        table.splitlines()[1])
    path = write(tmp_path, "log.csv", good_text, machine=False)
    (tmp_path / "log.machine.toml").write_text(body)
    out = bounded(pio.read, path)
    assert out.project_error, out
    assert "log.machine.toml" in out.error_text and key in out.error_text, out.error_text


def test_no_machine_for_a_csv(bounded, tmp_path, good_text):
    path = write(tmp_path, "anon.csv", good_text, machine=False)
    read_error(bounded(pio.read, path), path, "no machine parameters", "anon.machine.toml")


# -- machine_id is free text, never a path -------------------------------------------------
def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _read_in(folder: Path, path: Path, machine_file=None):
    """Read with ``folder`` as the working directory (a relative path made from the id
    would land there)."""
    here = os.getcwd()
    os.chdir(folder)
    try:
        return pio.read(path, machine_file=machine_file)
    finally:
        os.chdir(here)


@pytest.mark.parametrize("machine_id", ["../../escape", "/abs-root/evil", "a/b/../../c",
                                        "..", "roller\x00.toml"])
def test_machine_id_never_a_path(bounded, tmp_path, good_text, machine_id):
    root = tmp_path / "root"
    deep = root / "a" / "b" / "work"
    deep.mkdir(parents=True)
    machine = Machine.from_mapping({**Machine.paper().to_mapping(), "machine_id": machine_id})
    mcap_path = cp.write_raw(deep / "log.mcap", cp.contract_messages(),
                             metadata=machine.to_mapping())
    csv_path = write(deep, "log.csv", good_text, machine=False)
    (deep / "log.machine.toml").write_text(machine_toml_text(machine))
    before = _tree(root)
    for path in (mcap_path, csv_path):
        rec = read_ok(bounded(_read_in, deep, path), path)
        assert rec.machine.machine_id == machine_id  # kept as text, verbatim
    assert _tree(root) == before  # no file or folder made anywhere under the tree
    assert not Path("/abs-root").exists()

import subprocess
import sys
from pathlib import Path

import pytest

import pipeline.io as pio
import pipeline.io.csv.reader
import pipeline.io.mcap.reader
from pipeline.errors import InputError, UnknownFormatError
from pipeline.io.csv.writer import write_csv
from pipeline.io.mcap.writer import write_mcap

from .conftest import make_recording


def test_dispatch_on_content_not_extension(tmp_path):
    rec = make_recording(duration_s=0.5)
    m = tmp_path / "log.dat"
    write_mcap(m, rec)
    c = tmp_path / "export.txt"
    write_csv(c, rec, machine_file=False)
    assert pio.detect_format(m) is pipeline.io.mcap.reader
    assert pio.detect_format(c) is pipeline.io.csv.reader
    assert pio.read(m).format == "mcap"
    assert pio.read(c, machine_file="paper").format == "csv"
    # A CSV named .mcap is still a CSV.
    wrong = tmp_path / "wrong.mcap"
    wrong.write_bytes(c.read_bytes())
    assert pio.read(wrong, machine_file="paper").format == "csv"


def test_unknown_format_names_the_supported_ones(tmp_path):
    p = tmp_path / "notes.csv"
    p.write_text("date,comment\n2024-01-01,wet\n")
    with pytest.raises(UnknownFormatError) as err:
        pio.read(p)
    assert "mcap (.mcap)" in str(err.value) and "csv (.csv)" in str(err.value)
    assert "notes.csv" in str(err.value)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        pio.read(tmp_path / "nope.mcap")


def test_an_mcap_log_is_read_without_the_csv_readers_imports(tmp_path):
    # the registry loads a format's reader when a file of it is read: an MCAP
    # log must not wait for pandas (the CSV reader's); a CSV export loads it.
    # The registered writers load only when a file is written.
    rec = make_recording(duration_s=0.5)
    m, c = tmp_path / "log.mcap", tmp_path / "log.csv"
    write_mcap(m, rec)
    write_csv(c, rec, machine_file=False)
    probe = ("import sys, pipeline.io as pio; pio.read(sys.argv[1], machine_file='paper'); "
             "print('pandas' in sys.modules, 'pipeline.io.csv.reader' in sys.modules, "
             "any(w in sys.modules for w in ('pipeline.io.mcap.writer', 'pipeline.io.csv.writer')))")
    for path, loaded in ((m, "False False False"), (c, "True True False")):
        out = subprocess.run([sys.executable, "-c", probe, str(path)], capture_output=True,
                             text=True, check=True, cwd=Path(__file__).resolve().parents[2])
        assert out.stdout.split("\n")[-2] == loaded, out.stdout

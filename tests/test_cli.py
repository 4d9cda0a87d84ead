"""The command line: modes, frf, and the analyze entry point."""

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pipeline
from pipeline.cli import main, parse_omega_grid
from pipeline.io.machine_file import write_machine_toml
from pipeline.model import Machine, cramer_amplitudes, natural_modes

ROOT = Path(__file__).resolve().parents[1]


def run(*args):
    return subprocess.run([sys.executable, "-m", "pipeline", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_modes_prints_the_paper_machine_frequencies():
    p = run("modes", "--machine", "paper", "--k1", "2e7")
    assert p.returncode == 0, p.stderr
    rows = [ln.split() for ln in p.stdout.splitlines() if ln.startswith("n")]
    assert [r[0] for r in rows] == ["n1", "n2", "n3"]
    got = np.array([float(r[1]) for r in rows])
    hz = np.array([float(r[2]) for r in rows])
    # omega_n3 of the corrected paper machine at k1 = 2e7 (model conventions)
    assert got[2] == pytest.approx(102.5, abs=0.05)
    np.testing.assert_allclose(hz, got / (2 * math.pi), rtol=1e-4)


def test_modes_json(capsys):
    assert main(["modes", "--machine", "paper", "--k1", "6e7", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    wn = [m["omega_n_rad_s"] for m in doc["modes"]]
    assert wn[2] == pytest.approx(174.7, abs=0.05)
    assert wn[0] == pytest.approx(12.23, abs=0.005)
    for m in doc["modes"]:
        shape = np.array([m["shape"]["x1_m"], m["shape"]["x_m"], m["shape"]["phi_rad"]])
        assert np.max(np.abs(shape)) == pytest.approx(1.0)
        assert m["f_n_hz"] == pytest.approx(m["omega_n_rad_s"] / (2 * math.pi))
    # the drum mode is mostly drum
    drum = doc["modes"][2]["shape"]
    assert drum["x1_m"] == 1.0 and abs(drum["x_m"]) < 0.1


def test_modes_with_a_machine_file(tmp_path, capsys):
    m = Machine(**{**Machine.paper().__dict__, "m1_kg": 3000.0, "k2_n_per_m": 1e-3})
    f = tmp_path / "heavy.machine.toml"
    write_machine_toml(f, m)
    assert main(["modes", "--machine", str(f), "--k1", "3e7", "--json"]) == 0
    wn3 = json.loads(capsys.readouterr().out)["modes"][2]["omega_n_rad_s"]
    assert wn3 == pytest.approx(math.sqrt(3e7 / 3000.0), rel=1e-6)


def test_frf_writes_the_contract_columns(tmp_path):
    out = tmp_path / "frf.csv"
    p = run("frf", "--machine", "paper", "--k1", "4e7", "--omega", "0:400:0.7",
            "--out", str(out))
    assert p.returncode == 0, p.stderr
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0])[:6] == ["omega_rad_s", "a1_mm", "ax_mm", "aphi_rad",
                                 "u_front_mm", "u_rear_mm"]
    w = np.array([float(r["omega_rad_s"]) for r in rows])
    assert w[0] == 0.0 and len(w) == 572 and w[-1] == pytest.approx(399.7)
    a1, ax, aphi = cramer_amplitudes(Machine.paper(), 4e7, w[1:])
    np.testing.assert_allclose([float(r["a1_mm"]) for r in rows[1:]], np.abs(a1) * 1e3, rtol=1e-8)
    np.testing.assert_allclose([float(r["ax_mm"]) for r in rows[1:]], np.abs(ax) * 1e3, rtol=1e-8)
    np.testing.assert_allclose([float(r["aphi_rad"]) for r in rows[1:]], np.abs(aphi), rtol=1e-8)
    front = np.abs(ax - 1.0 * aphi) * 1e3
    np.testing.assert_allclose([float(r["u_front_mm"]) for r in rows[1:]], front, rtol=1e-8)
    # undamped: phases are 0 or 180 degrees
    ph = np.array([float(r["a1_phase_deg"]) for r in rows[1:]])
    assert np.all(np.isclose(ph, 0.0) | np.isclose(np.abs(ph), 180.0))
    assert list(tmp_path.iterdir()) == [out]


def test_frf_with_soil_damping_caps_the_resonance(tmp_path):
    out = tmp_path / "d.csv"
    wn3 = natural_modes(Machine.paper(), 2e7).omega_n3_rad_s
    assert main(["frf", "--machine", "paper", "--k1", "2e7", "--c1", "2e5", "--quiet",
                 "--omega", f"{wn3}:{wn3}:1", "--out", str(out)]) == 0
    row = next(csv.DictReader(out.open()))
    # at resonance the soil damper carries the force: |x1| ~ m0r w^2 / (c1 w)
    assert float(row["a1_mm"]) == pytest.approx(2.0 * wn3 / 2e5 * 1e3, rel=0.05)
    assert -90.0 == pytest.approx(float(row["a1_phase_deg"]), abs=5.0)


@pytest.mark.parametrize("args", [
    ["modes", "--machine", "no-such-file.toml", "--k1", "2e7"],
    ["modes", "--machine", "paper", "--k1", "-5"],
    ["modes", "--machine", "paper", "--k1", "soft"],
    ["frf", "--machine", "paper", "--k1", "2e7", "--omega", "0:400", "--out", "x.csv"],
    ["frf", "--machine", "paper", "--k1", "2e7", "--omega", "10:0:1", "--out", "x.csv"],
    ["frf", "--machine", "paper", "--k1", "2e7", "--omega", "0:1:1",
     "--out", "no/such/dir/x.csv"],
    ["modes"],
    [],
])
def test_errors_are_one_line_exit_2(args, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(args)
    except SystemExit as stop:  # argparse usage errors
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "error" in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_process_error_has_no_traceback():
    p = run("frf", "--machine", "paper", "--k1", "2e7", "--omega", "0:1:1",
            "--out", "no/such/dir/x.csv")
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("error: ")


def test_bad_machine_file_error_names_file_and_key(tmp_path, capsys):
    f = tmp_path / "bad.machine.toml"
    write_machine_toml(f, Machine.paper())
    f.write_text(f.read_text().replace("m1_kg = 2000.0", "m1_kg = 0"))
    assert main(["modes", "--machine", str(f), "--k1", "2e7"]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and "'m1_kg' = 0.0" in err


def test_omega_grid_parsing():
    np.testing.assert_allclose(parse_omega_grid("0:400:0.5")[[0, -1]], [0.0, 400.0])
    assert parse_omega_grid("0:400:0.5").size == 801
    assert parse_omega_grid("0.1:0.3:0.1").size == 3
    assert parse_omega_grid("5:5:1").tolist() == [5.0]


def test_analyze_is_registered_with_its_options(monkeypatch):
    import types

    seen = {}
    fake = types.ModuleType("pipeline.batch")

    def run_analyze(args):
        seen.update(vars(args))
        return 7

    fake.run_analyze = run_analyze
    # the command reaches the module through the package (pipeline.batch)
    monkeypatch.setattr(pipeline, "batch", fake)
    code = main(["analyze", "a.mcap", "logs", "--out", "res", "--machine", "paper",
                 "--workers", "3", "--scheduler", "tcp://127.0.0.1:8786", "--quiet", "--resume"])
    assert code == 7
    assert seen["paths"] == ["a.mcap", "logs"] and seen["out"] == "res"
    assert seen["machine"] == "paper" and seen["workers"] == 3
    assert seen["scheduler"] == "tcp://127.0.0.1:8786" and seen["quiet"] and seen["resume"]
    main(["analyze", "x.csv", "--out", "r"])
    assert seen["machine"] is None and seen["workers"] is None  # every core (batch.usable_cores)
    assert not seen["quiet"] and not seen["resume"] and seen["scheduler"] is None


@pytest.mark.parametrize("argv", [["--help"], ["analyze", "--help"], ["modes"]])
def test_help_and_usage_errors_load_no_stage(argv):
    """--help and a usage error answer without importing numpy, scipy, the readers or
    a stage (start-up time is measured and recorded, not asserted). A module the
    command line names for later (a ``lazy_loader`` proxy, not yet run) is not
    an import."""
    code = ("import sys\nfrom pipeline.cli import main\n"
            f"try:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
            "heavy = [m for m in ('numpy', 'scipy', 'pipeline.model', 'pipeline.io.registry', "
            "'pipeline.io.machine_file', 'pipeline.io.mcap.reader', 'pipeline.io.csv.reader', "
            "'pipeline.fit', 'pipeline.batch', 'matplotlib', 'rerun') "
            "if m in sys.modules and type(sys.modules[m]).__name__ != '_LazyModule']\n"
            "print(heavy)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == "[]"

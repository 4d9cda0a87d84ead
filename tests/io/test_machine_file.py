"""Machine files and the contract's precedence for a log's machine."""

import os

import pytest

from pipeline.errors import InputError
from pipeline.io.machine_file import (
    beside_log_path,
    machine_from_cli,
    paper_machine_path,
    read_machine_toml,
    resolve_machine,
    write_machine_toml,
)
from pipeline.model import Machine, MachineError

PAPER_STRINGS = {
    "m1_kg": "2000", "m2_kg": "4500", "m3_kgm2": "32000", "m23_kgm": "1000",
    "k2_n_per_m": "1e6", "k3_n_per_m": "1.25e6", "a_m": "1", "b_m": "2", "m0r_kgm": "2",
}


def other_machine(**kw) -> Machine:
    return Machine(**{**Machine.paper().__dict__, "m1_kg": 2500.0, "machine_id": "other", **kw})


def test_shipped_paper_file_is_the_paper_machine_undamped():
    p = paper_machine_path()
    assert p.is_file()
    m = read_machine_toml(p)
    assert m == Machine.paper()
    assert m.c2_ns_per_m == 0.0 and m.c3_ns_per_m == 0.0
    text = p.read_text()
    assert text.startswith("#") and "[machine]" in text
    assert "c2_ns_per_m" not in text.split("[machine]")[1]


def test_write_then_read_round_trips_exactly(tmp_path):
    m = other_machine(c2_ns_per_m=1.0 / 3.0, k3_n_per_m=1.2345678901234567e6)
    p = tmp_path / "m.machine.toml"
    write_machine_toml(p, m, header="test machine\nsecond line")
    assert read_machine_toml(p) == m
    text = p.read_text()
    assert text.startswith("# test machine\n# second line\n")
    assert [f.name for f in tmp_path.iterdir()] == ["m.machine.toml"]  # no temp file left


def test_write_is_atomic_on_failure(tmp_path, monkeypatch):
    p = tmp_path / "m.machine.toml"
    write_machine_toml(p, Machine.paper())
    before = p.read_bytes()

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        write_machine_toml(p, other_machine())
    assert p.read_bytes() == before
    assert [f.name for f in tmp_path.iterdir()] == ["m.machine.toml"]


def test_string_values(tmp_path):
    p = tmp_path / "s.toml"
    body = "\n".join(f'{k} = "{v}"' for k, v in PAPER_STRINGS.items())
    p.write_text(f"[machine]\n{body}\n")
    assert read_machine_toml(p) == Machine(**{**Machine.paper().__dict__, "machine_id": ""})


def test_misspelt_key_is_refused_naming_the_closest(tmp_path):
    # the case: c2_Ns_per_m used to give c2 = 0 without a word
    p = tmp_path / "typo.toml"
    body = "\n".join(f'{k} = "{v}"' for k, v in PAPER_STRINGS.items() if k != "c2_ns_per_m")
    p.write_text(f"[machine]\n{body}\nc2_Ns_per_m = 20000.0\n")
    with pytest.raises(InputError) as err:
        read_machine_toml(p)
    msg = str(err.value)
    assert str(p) in msg
    assert "unknown key 'c2_Ns_per_m' in [machine]; did you mean 'c2_ns_per_m'?" in msg


def test_unknown_table_is_refused_and_input_table_is_known(tmp_path):
    body = "\n".join(f'{k} = "{v}"' for k, v in PAPER_STRINGS.items())
    p = tmp_path / "t.toml"
    p.write_text(f"[machine]\n{body}\n[inptu]\nx = 1\n")
    with pytest.raises(InputError, match=r"unknown table or key \[inptu\].*did you mean 'input'"):
        read_machine_toml(p)
    p.write_text(f'[machine]\n{body}\n[input.drum_accel]\ncolumn = "Bandage"\n')
    assert read_machine_toml(p).m1_kg == Machine.paper().m1_kg


def test_every_contract_v2_key_is_known(tmp_path):
    from pipeline.model.machine import KNOWN_KEYS

    body = "\n".join(f'{k} = "{v}"' for k, v in PAPER_STRINGS.items())
    given = set(PAPER_STRINGS)
    extra = {"phase_ref_rad": 1.5707963, "drum_gain_tol": 0.02, "m1_kg_tol": 0.02,
             "c2_ns_per_m_tol": 0.5, "drum_range_mps2": 800.0, "rpm_max": 3000.0,
             "antenna_forward_m": 1.2, "drum_width_m": 2.1}
    assert set(extra) <= set(KNOWN_KEYS)
    lines = "\n".join(f"{k} = {v}" for k, v in extra.items() if k not in given)
    p = tmp_path / "v2.toml"
    p.write_text(f"[machine]\n{body}\n{lines}\n")
    assert read_machine_toml(p).m1_kg == Machine.paper().m1_kg


def test_syntax_error_names_file_and_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[machine]\nm1_kg = = 2000\n")
    with pytest.raises(InputError) as err:
        read_machine_toml(p)
    assert str(p) in str(err.value)
    assert "TOML syntax error" in str(err.value) and "line 2" in str(err.value)


def test_missing_table_and_missing_file(tmp_path):
    p = tmp_path / "notable.toml"
    p.write_text("[roller]\nm1_kg = 2000\n")
    with pytest.raises(InputError, match=r"no \[machine\] table \(found: roller\)"):
        read_machine_toml(p)
    with pytest.raises(InputError, match="not found"):
        read_machine_toml(tmp_path / "absent.toml")


@pytest.mark.parametrize(("key", "value", "reason"), [
    ("m1_kg", '"heavy"', "not a decimal number"),
    ("k2_n_per_m", "-1.0e6", "> 0"),
    ("m23_kgm", "1.0e6", "positive definite"),
    ("b_m", "true", "boolean"),
])
def test_bad_value_names_file_key_and_value(tmp_path, key, value, reason):
    p = tmp_path / "v.toml"
    lines = [f"{k} = {value if k == key else v}" for k, v in PAPER_STRINGS.items()]
    p.write_text("[machine]\n" + "\n".join(lines) + "\n")
    with pytest.raises(MachineError) as err:
        read_machine_toml(p)
    msg = str(err.value)
    assert str(p) in msg and repr(key) in msg and reason in msg


def test_missing_key_names_file_and_key(tmp_path):
    p = tmp_path / "k.toml"
    lines = [f"{k} = {v}" for k, v in PAPER_STRINGS.items() if k != "k3_n_per_m"]
    p.write_text("[machine]\n" + "\n".join(lines) + "\n")
    with pytest.raises(MachineError, match="'k3_n_per_m'.*missing") as err:
        read_machine_toml(p)
    assert str(p) in str(err.value)


def test_beside_log_path():
    assert beside_log_path("site/run7.mcap").as_posix() == "site/run7.machine.toml"
    assert beside_log_path("run7.csv").name == "run7.machine.toml"


def test_precedence_cli_over_beside_over_metadata(tmp_path):
    log = tmp_path / "run7.mcap"
    log.write_bytes(b"")
    meta = {**PAPER_STRINGS, "machine_id": "from-metadata"}
    m, src = resolve_machine(log, None, meta)
    assert m.machine_id == "from-metadata" and src == "roller metadata record"

    write_machine_toml(tmp_path / "run7.machine.toml", other_machine(machine_id="beside"))
    m, src = resolve_machine(log, None, meta)
    assert m.machine_id == "beside" and "beside the log" in src

    cli = tmp_path / "cli.toml"
    write_machine_toml(cli, other_machine(machine_id="cli"))
    m, src = resolve_machine(log, cli, meta)
    assert m.machine_id == "cli" and str(cli) in src


def test_no_machine_anywhere_names_the_three_places(tmp_path):
    log = tmp_path / "run8.csv"
    with pytest.raises(InputError) as err:
        resolve_machine(log, None, None)
    msg = str(err.value)
    assert str(log) in msg
    assert "--machine" in msg and "run8.machine.toml" in msg and "'roller' metadata" in msg
    with pytest.raises(InputError):
        resolve_machine(log, "", {})


def test_bad_metadata_names_log_and_key(tmp_path):
    log = tmp_path / "run9.mcap"
    with pytest.raises(MachineError) as err:
        resolve_machine(log, None, {**PAPER_STRINGS, "m2_kg": "4,5e3"})
    assert "run9.mcap" in str(err.value) and "'m2_kg'" in str(err.value)


def test_machine_paper_keyword(tmp_path, monkeypatch):
    m, src = machine_from_cli("paper")
    assert m == Machine.paper() and "paper.machine.toml" in src
    # also from resolve_machine, beating a file beside the log
    log = tmp_path / "run1.mcap"
    write_machine_toml(tmp_path / "run1.machine.toml", other_machine())
    assert resolve_machine(log, "paper", None)[0] == Machine.paper()
    # without the shipped file, the word still means the paper machine
    import pipeline.io.machine_file as mf

    monkeypatch.setattr(mf, "paper_machine_path", lambda: tmp_path / "absent.toml")
    m, src = machine_from_cli("paper")
    assert m == Machine.paper() and "built-in" in src


def test_unknown_key_and_implausible_value_are_listed_together(tmp_path):
    # the strict file (unknown keys) and the value checks report in one error
    strings = {**PAPER_STRINGS, "k2_n_per_m": "1e15"}
    body = "\n".join(f'{k} = "{v}"' for k, v in strings.items())
    p = tmp_path / "both.toml"
    p.write_text(f"[machine]\n{body}\nc2_Ns_per_m = 20000.0\n")
    with pytest.raises(InputError) as err:
        read_machine_toml(p)
    msg = str(err.value)
    assert "unknown key 'c2_Ns_per_m' in [machine]; did you mean 'c2_ns_per_m'?" in msg
    assert "'k2_n_per_m'" in msg and "plausible range" in msg


def test_amplitude_settings_as_toml_lists_round_trip(tmp_path):
    body = "\n".join(f'{k} = "{v}"' for k, v in PAPER_STRINGS.items())
    p = tmp_path / "amp.machine.toml"
    p.write_text(f"[machine]\n{body}\nm0r_settings_kgm = [2.0, 1.0]\n"
                 "phase_ref_rad_settings = [1.5707963, -1.5707963]\n"
                 "drum_sensor_resonance_hz = 4000.0\nlogger_lowpass_hz_tol = 5.0\n")
    m = read_machine_toml(p)
    assert m.m0r_settings_kgm == (2.0, 1.0)
    assert m.phase_ref_rad_settings == (1.5707963, -1.5707963)
    out = tmp_path / "written.machine.toml"
    write_machine_toml(out, m)
    assert "m0r_settings_kgm = [" in out.read_text()  # a TOML list, not a string
    assert read_machine_toml(out) == m


def test_amplitude_settings_from_a_roller_record(tmp_path):
    log = tmp_path / "run.mcap"
    meta = {**PAPER_STRINGS, "m0r_settings_kgm": "2.0,1.0", "phase_ref_rad_settings": "0,3.1"}
    m, _ = resolve_machine(log, None, meta)
    assert m.m0r_settings_kgm == (2.0, 1.0) and m.phase_ref_rad_settings == (0.0, 3.1)


def test_bad_settings_in_a_machine_file_are_named_with_the_file(tmp_path):
    body = "\n".join(f'{k} = "{v}"' for k, v in PAPER_STRINGS.items())
    p = tmp_path / "bad.machine.toml"
    p.write_text(f'[machine]\n{body}\nm0r_settings_kgm = [2.0, -1.0]\n'
                 'phase_ref_rad_settings = [0.0]\n')
    with pytest.raises(MachineError) as err:
        read_machine_toml(p)
    assert str(p) in str(err.value)
    assert "entry 2 of 2 must be > 0" in str(err.value)
    assert "1 angle(s) for 2 amplitude setting(s)" in str(err.value)


def test_no_tolerance_key_of_the_settings_own(tmp_path):
    body = "\n".join(f'{k} = "{v}"' for k, v in PAPER_STRINGS.items())
    p = tmp_path / "tol.machine.toml"
    p.write_text(f"[machine]\n{body}\nm0r_settings_kgm = [2.0, 1.0]\n"
                 "m0r_settings_kgm_tol = 0.02\n")
    with pytest.raises(InputError, match="unknown key 'm0r_settings_kgm_tol' in "
                       r"\[machine\]; did you mean"):
        read_machine_toml(p)

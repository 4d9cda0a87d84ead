"""The [input] mapping: strict keys, scales and offsets, where it comes from."""

from __future__ import annotations

import pytest

from pipeline.errors import InputError
from pipeline.io.input_map import parse_input_table, read_input_file, resolve_input
from pipeline.io.machine_file import write_machine_toml
from pipeline.model import Machine
from pipeline.model.machine import G_MPS2

from ..foreign_logs import PROFILES


def test_the_shipped_profiles_parse():
    for name, path in PROFILES.items():
        m = read_input_file(path)
        assert set(m.channels) >= {"drum_accel", "frame_front_accel", "frame_rear_accel",
                                   "vibrator_rpm"}, name


def test_scale_g_and_remove_gravity():
    m = parse_input_table({"drum_accel": {"topic": "/imu/drum", "field": "a.z", "scale": "g",
                                          "offset": "remove gravity"}}, "p.toml")
    ch = m.channels["drum_accel"]
    assert ch.factor == G_MPS2 and ch.offset == G_MPS2
    assert ch.time == "header.stamp"  # a ROS 2 stamp unless the mapping says otherwise


def test_unknown_key_names_the_closest():
    with pytest.raises(InputError) as err:
        parse_input_table({"drum_accel": {"topic": "/imu/drum", "feild": "a.z"}}, "p.toml")
    assert "unknown key 'feild' in [input.drum_accel]; did you mean 'field'?" in str(err.value)
    with pytest.raises(InputError, match="unknown key 'drum_acel'.*did you mean 'drum_accel'"):
        parse_input_table({"drum_acel": {"column": "x"}}, "p.toml")


@pytest.mark.parametrize("table, words", [
    ({"drum_accel": {"topic": "/a", "scale": "g"}}, "scale need(s) a field"),
    ({"drum_accel": {"topic": "/a", "time": "ts"}}, "the contract's own message"),
    ({"drum_accel": {"field": "z"}}, "names neither a topic nor a column"),
    ({"drum_accel": {"column": "a", "scale": "furlong"}}, "unknown unit"),
    ({"drum_accel": {"column": "a", "scale": 0}}, "non-zero"),
    ({"vibrator_rpm": {"column": "a", "offset": "remove gravity"}}, "accelerations only"),
    ({"csv": {"decimal": ";"}}, "'.' or ','"),
    ({"csv": {"time_format": "excel"}}, "seconds, iso"),
    ({"csv": {"delimitr": ";"}}, "did you mean 'delimiter'"),
])
def test_bad_values_are_named(table, words):
    with pytest.raises(InputError) as err:
        parse_input_table(table, "p.toml")
    assert words in str(err.value) and "p.toml" in str(err.value)


def test_input_file_wins_over_the_machine_file_table(tmp_path):
    log = tmp_path / "run.csv"
    beside = tmp_path / "run.machine.toml"
    write_machine_toml(beside, Machine.paper())
    assert resolve_input(log, None, None) is None
    with open(beside, "a") as fh:
        fh.write('\n[input.drum_accel]\ncolumn = "Bandage [g]"\n')
    assert resolve_input(log, None, None).channels["drum_accel"].column == "Bandage [g]"
    profile = tmp_path / "p.toml"
    profile.write_text('[input.drum_accel]\ncolumn = "Drum"\n')
    assert resolve_input(log, profile, None).channels["drum_accel"].column == "Drum"


def test_input_file_is_strict(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text('[inputs.drum_accel]\ncolumn = "Drum"\n')
    with pytest.raises(InputError, match="no \\[input\\] table"):
        read_input_file(p)
    p.write_text('[input.drum_accel]\ncolumn = "Drum"\n[machin]\nm1_kg = 1\n')
    with pytest.raises(InputError, match="unknown table \\[machin\\]; did you mean 'machine'"):
        read_input_file(p)

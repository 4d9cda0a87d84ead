"""The amplitude settings (contract v3 ``m0r_settings_kgm``, ``phase_ref_rad_settings``):
read from lists and comma-separated strings, checked, written back."""

import dataclasses
import math

import pytest

from pipeline.model import Machine, MachineError

PAPER = Machine.paper().to_mapping()


def test_comma_separated_string_list_and_tuple_read_alike():
    want = (2.0, 1.0)
    for value in ("2.0,1.0", " 2.0 , 1.0 ", [2.0, 1.0], (2, "1.0")):
        m = Machine.from_mapping({**PAPER, "m0r_settings_kgm": value,
                                  "phase_ref_rad_settings": "0,3.14159"})
        assert m.m0r_settings_kgm == want
        assert m.phase_ref_rad_settings == (0.0, 3.14159)
        assert all(isinstance(v, float) for v in m.m0r_settings_kgm)


def test_absent_or_empty_is_no_settings():
    assert Machine.from_mapping(PAPER).m0r_settings_kgm == ()
    m = Machine.from_mapping({**PAPER, "m0r_settings_kgm": "", "phase_ref_rad_settings": []})
    assert m.m0r_settings_kgm == () and m.phase_ref_rad_settings == ()


def test_to_mapping_round_trips_as_comma_separated_strings():
    m = dataclasses.replace(Machine.paper(), m0r_settings_kgm=(2.0, 1.0 / 3.0),
                            phase_ref_rad_settings=(math.pi / 2, -math.pi / 2))
    out = m.to_mapping()
    assert out["m0r_settings_kgm"] == f"2.0,{1.0 / 3.0!r}"
    assert Machine.from_mapping(out) == m
    assert "m0r_settings_kgm" not in Machine.paper().to_mapping()


def test_every_bad_entry_is_named_at_once():
    with pytest.raises(MachineError) as err:
        Machine.from_mapping({**PAPER, "m1_kg": "-1", "m0r_settings_kgm": "2.0,abc,-1,5000",
                              "phase_ref_rad_settings": "0,1"}, where="run7.mcap")
    msg = str(err.value)
    assert "run7.mcap" in msg
    assert "'m1_kg' = -1.0: must be > 0" in msg
    assert "'m0r_settings_kgm' = 'abc': entry 2 of 4: not a decimal number" in msg
    assert "'m0r_settings_kgm' = -1.0: entry 3 of 4 must be > 0" in msg
    assert "'m0r_settings_kgm' = 5000.0: entry 4 of 4 outside the plausible range" in msg
    assert "2 angle(s) for 4 amplitude setting(s)" in msg
    keys = [k for k, _, _ in err.value.problems]
    assert keys.count("m0r_settings_kgm") == 3


@pytest.mark.parametrize(("values", "text"), [
    ({"m0r_settings_kgm": "2.0,nan"}, "entry 2 of 2: not a finite number"),
    ({"m0r_settings_kgm": "2.0,"}, "entry 2 of 2 is empty"),
    ({"m0r_settings_kgm": "0,1"}, "entry 1 of 2 must be > 0"),
    ({"m0r_settings_kgm": True}, "expected a list of numbers"),
    ({"m0r_settings_kgm": {"a": 1}}, "expected a list of numbers"),
    ({"phase_ref_rad_settings": "0"}, "given without m0r_settings_kgm"),
    ({"m0r_settings_kgm": "2,1", "phase_ref_rad_settings": "0,1,2"}, "3 angle(s) for 2"),
    ({"m0r_settings_kgm": "2,1", "phase_ref_rad_settings": "0,100"}, "entry 2 of 2 outside"),
])
def test_bad_settings_are_refused(values, text):
    with pytest.raises(MachineError, match=r"phase_ref_rad_settings|m0r_settings_kgm") as err:
        Machine.from_mapping({**PAPER, **values})
    assert text in str(err.value)


def test_list_problems_named_even_without_the_required_keys():
    with pytest.raises(MachineError) as err:
        Machine.from_mapping({"m0r_settings_kgm": "2,-1"})
    assert "entry 2 of 2 must be > 0" in str(err.value)


def test_direct_construction_is_checked_and_normalized():
    m = dataclasses.replace(Machine.paper(), m0r_settings_kgm=[2, 1])
    assert m.m0r_settings_kgm == (2.0, 1.0)
    hash(m)  # a tuple, so the machine stays hashable
    with pytest.raises(MachineError, match="entry 1 of 1: not a finite number"):
        dataclasses.replace(Machine.paper(), m0r_settings_kgm=(math.inf,))


def test_m0r_tolerance_applies_to_the_settings_no_key_of_their_own():
    from pipeline.model.machine import KNOWN_KEYS

    assert "m0r_settings_kgm" in KNOWN_KEYS and "phase_ref_rad_settings" in KNOWN_KEYS
    assert "m0r_settings_kgm_tol" not in KNOWN_KEYS
    assert "phase_ref_rad_settings_tol" not in KNOWN_KEYS
    for key in ("drum_sensor_resonance_hz_tol", "logger_lowpass_hz_tol", "m0r_kgm_tol"):
        assert key in KNOWN_KEYS

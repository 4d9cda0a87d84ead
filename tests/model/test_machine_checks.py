"""Machine parameters that are numbers but not a roller: every problem, at once."""

import math

import pytest

from pipeline.model import Machine, MachineError
from pipeline.model.machine_checks import PLAUSIBLE

from .test_machine import PAPER_KEYS


def _error(**changes) -> MachineError:
    with pytest.raises(MachineError) as err:
        Machine.from_mapping({**PAPER_KEYS, **changes}, where="run7.machine.toml")
    return err.value


def test_m23_implying_a_negative_chassis_mass_is_rejected():
    # m23 = 1e4 keeps the mass matrix positive definite (4.5e3 * 32e3 > 1e8) but puts
    # m' = m23/b = 5000 kg into the traction group of a 4500 kg m2
    assert 4.5e3 * 32e3 - 1e4**2 > 0
    err = _error(m23_kgm="1e4")
    assert err.key == "m23_kgm" and err.value == 1e4
    assert "chassis mass m = m2 - m23/b = -500 kg" in str(err)
    assert str(err).startswith("run7.machine.toml: ")


def test_m23_implying_a_negative_pitch_inertia_is_rejected():
    # J = m3 - m23*b: with m3 = 1500 and m23 = 1000, b = 2, J = -500 kg m^2
    err = _error(m3_kgm2="1500")
    assert any("pitch inertia J = m3 - m23*b = -500 kg m^2" in r for _, _, r in err.problems)


def test_every_problem_is_reported_not_only_the_first():
    err = _error(m1_kg="-1", k2_n_per_m="0", a_m="x", m0r_kgm="5e4", c2_ns_per_m="-3")
    keys = [k for k, _, _ in err.problems]
    assert set(keys) == {"m1_kg", "k2_n_per_m", "a_m", "m0r_kgm", "c2_ns_per_m"}
    text = str(err)
    assert text.startswith("run7.machine.toml: 5 machine parameter errors: ")
    for key in keys:
        assert repr(key) in text
    assert err.key == keys[0]  # the first, for callers that name one key


def test_a_missing_key_and_a_bad_value_are_both_named():
    values = {k: v for k, v in PAPER_KEYS.items() if k != "b_m"}
    with pytest.raises(MachineError) as err:
        Machine.from_mapping({**values, "m1_kg": "-5"})
    assert {k for k, _, _ in err.value.problems} == {"b_m", "m1_kg"}


@pytest.mark.parametrize("key", sorted(k for k in PLAUSIBLE if PLAUSIBLE[k][1] < math.inf))
def test_each_key_has_a_plausible_range_named_in_the_error(key):
    lo, hi = PLAUSIBLE[key]
    err = _error(**{key: repr(hi * 10 if hi > 0 else hi + 10)})
    (reason,) = [r for k, _, r in err.problems if k == key and "plausible" in r]
    assert reason == f"outside the plausible range for a roller, {lo:g} to {hi:g}"
    assert repr(key) in str(err)


def test_values_inside_every_range_pass():
    m = Machine.from_mapping({**PAPER_KEYS, "drum_range_mps2": "490", "rpm_max": "3000",
                              "m1_kg_tol": "0.05", "c2_ns_per_m_tol": "0.7"})
    assert m.rpm_max == 3000.0 and m.tolerance("m1_kg") == 0.05


def test_tolerance_beyond_belief_is_named():
    err = _error(m1_kg_tol="2.5")
    assert err.key == "m1_kg_tol" and "relative standard uncertainty above 1" in str(err)

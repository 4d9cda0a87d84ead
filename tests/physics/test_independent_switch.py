"""The independent simulator's change of amplitude setting inside a pass:
the eccentric force against the moment's height differentiated numerically,
and the drum's steady amplitude on either side of the change against the
ratio of the settings (a linear drum on bilateral soil); and the honesty
batch's log carrying the settings, the logged setting and the pulse's
undeclared latency as the contract writes them."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.io import read

from . import independent as ind
from .honesty_batch import LogPlan, PassPlan, machine_file, write_logs

DRIVE = ind.PassDrive(264.0, 1.0, 4.0, 1.0, t_idle=0.5, m0r_switch_t_s=3.0, m0r_ratio=0.5,
                      m0r_switch_s=0.3)


def test_force_is_the_moments_second_derivative():
    # minus the second derivative of m0r g(t) sin(theta), by central
    # differences of the closed-form angle and moment, across the transition
    t = np.linspace(2.9, 3.4, 2001)
    h = 1e-5
    height = lambda tt: (ind.m0r_profile([DRIVE], tt)[0]  # noqa: E731
                         * np.sin(ind.drive_arrays([DRIVE], tt)[2]))[0]
    numeric = -2.0 * (height(t + h) - 2.0 * height(t) + height(t - h)) / h**2
    force = ind.eccentric_force(np.array([2.0]), [DRIVE], t)[0]
    scale = 2.0 * 264.0**2
    # g'' jumps at the transition's ends (a raised cosine): a central
    # difference straddling a jump is no derivative there
    away = (np.abs(t - 3.0) > 3 * h) & (np.abs(t - 3.3) > 3 * h)
    assert np.max(np.abs(force - numeric)[away]) < 1e-5 * scale
    # and the switch is there: the force's amplitude halves across it
    before, after = np.abs(force[t < 3.0]).max(), np.abs(force[t > 3.3]).max()
    assert abs(after / before - 0.5) < 0.01


def test_drum_amplitude_follows_the_setting():
    roller = ind.TrueRoller.of(machine_file("paper"))
    soil = ind.Soil(2e7, 0.2)
    res = ind.simulate_batch([roller], [soil], [DRIVE])
    t, a = res.t_s, res.accel_mps2[0, :, 0]
    th = ind.drive_arrays([DRIVE], t)[2][0]

    def order1(t0, t1):
        m = (t >= t0) & (t < t1)
        return abs(np.mean(a[m] * np.exp(-1j * th[m]))) * 2.0

    # 1 s after the run-up, and from 0.5 s after the transition: the drum's
    # transient (zeta 0.2 at omega_n3 ~ 100 rad/s) has died out by then
    ratio = order1(3.8, 5.3) / order1(2.0, 3.0)
    print(f"\ndrum order-1 amplitude after / before the switch: {ratio:.5f} (settings 0.5)")
    assert abs(ratio - 0.5) < 2e-3


def test_settings_and_latency_reach_the_log(tmp_path):
    """The log as written: the machine file's settings, the logged setting at
    each pass's start and change, the pulses late by the undeclared delay."""
    passes = (PassPlan(2e7, 0.2, 264.0, 1.0, 1.0, t_steady=2.0, m0r_kgm=1.0),
              PassPlan(2e7, 0.2, 264.0, 1.0, 1.0, t_steady=2.0, switch_to_kgm=1.0,
                       switch_t_s=1.5))
    plan = LogPlan("settings", "paper", {}, 1.0, 1.0, passes, m0r_settings_kgm=(2.0, 1.0),
                   amplitude_logged=True, pulse_jitter_s=0.0, pulse_delay_s=0.5e-3)
    (path, truth), = write_logs(tmp_path, [plan])
    rec = read(path)
    assert rec.machine.m0r_settings_kgm == (2.0, 1.0) and rec.machine.m0r_kgm == 2.0
    assert rec.machine.phase_pulse_delay_s == 0.0
    amp = rec.amplitude
    assert amp is not None
    assert amp.m0r_kgm.tolist() == [1.0, 2.0, 1.0]
    assert amp.t_s[2] == pytest.approx(truth[1]["switch_t_s"], abs=1e-6)
    # the first pulse of the log: theta = 2 pi, 0.5 ms late
    first = ind.PassDrive(264.0, 1.0, 2.0, 1.0)
    t = np.arange(0.0, first.duration_s, 1e-5)
    true = np.interp(2 * np.pi, ind.drive_arrays([first], t)[2][0], t)
    assert rec.phase_pulse_t_s[0] - true == pytest.approx(0.5e-3, abs=2e-6)

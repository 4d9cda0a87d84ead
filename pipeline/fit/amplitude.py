"""The amplitude setting a pass ran at (contract v3), and the machine the fit
works with for it.

Most rollers have two or more amplitude settings: eccentric moments
``m0r_settings_kgm`` (and, for drums that change amplitude by reversing the
eccentric shaft, the pulse's reference angle at each, ``phase_ref_rad_settings``).
The drum's acceleration is linear in ``m0r``, so a pass at the low setting
fitted with the high one reads its amplitude scale a factor off: not a unit
error, a setting. Where the log says which setting was in force
(``/vibrator/amplitude``, CSV ``m0r_kgm``) every sample's force uses it
(evidence ``logged``); where it does not and several are declared, each pass's
setting is found among them from the drum's amplitude scale (``inferred``,
:func:`nearest_setting`); where only ``m0r_kgm`` is given, that one is in force
(``machine_file``).

A change inside a pass is located in time (logged, or a step of the steady
drum amplitude by a ratio of two declared settings, :func:`amplitude_step`):
the run-up is fitted with the setting before it and the run-down with the one
after, and the stiffness track is split there.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

LOGGED, INFERRED, MACHINE_FILE = "logged", "inferred", "machine_file"
#: Half-width (s) of the stretch around a change of setting left out of the
#: track: the order tracker's low-pass (0.28 s wide) and the eccentric's own
#: transition (hydraulic amplitude changes take a few tenths of a second).
SWITCH_GUARD_S = 0.6
#: Least step of the steady drum amplitude read as a change of setting (log):
#: above resonance ``d ln A / d ln k1`` is below 0.4, so the soil would have
#: to change by a factor 2 to step the amplitude by 30 %.
MIN_STEP_LOG = math.log(1.3)
#: Largest log distance between a measured step (or scale) and a declared
#: ratio (or setting) taken as a match: a step's noise, the scale's prior.
MATCH_LOG = 0.12

__all__ = ["INFERRED", "LOGGED", "MACHINE_FILE", "PassSetting", "amplitude_step",
           "nearest_setting", "pass_machine", "pass_setting", "setting_track_points"]


@dataclass(frozen=True)
class PassSetting:
    """The setting of one pass: its eccentric moment (kg m; before the change
    for a pass switched inside), where that comes from, and a change inside
    the pass (its time, s, and the moment after it; NaN without)."""

    m0r_kgm: float
    evidence: str
    switch_t_s: float = math.nan
    m0r_after_kgm: float = math.nan

    @property
    def switched(self) -> bool:
        return math.isfinite(self.switch_t_s)

    @property
    def ratio_after(self) -> float:
        """The moment after the change over the one before (1 without one)."""
        return self.m0r_after_kgm / self.m0r_kgm if self.switched else 1.0


def settings_of(machine) -> tuple[float, ...]:
    """The declared settings, or the one ``m0r_kgm``."""
    return tuple(machine.m0r_settings_kgm) or (float(machine.m0r_kgm),)


def phase_ref_of(machine, m0r_kgm: float) -> float:
    """The pulse's reference angle at the setting ``m0r_kgm`` (rad)."""
    refs, settings = machine.phase_ref_rad_settings, machine.m0r_settings_kgm
    if refs and settings:
        j = int(np.argmin([abs(math.log(m0r_kgm / s)) for s in settings]))
        return float(refs[j])
    return float(machine.phase_ref_rad)


def pass_setting(machine, amplitude, window) -> PassSetting | None:
    """The setting of a pass as far as the log and the machine file say;
    None where it must be inferred from the data (several declared, none logged).

    ``amplitude`` is the recording's :class:`~pipeline.recording.AmplitudeSeries`
    or None; a change is taken from the last entry inside the pass that
    differs from the one in force at its start.
    """
    if amplitude is not None and amplitude.t_s.size:
        held = amplitude.window(window.t_start_s, window.t_end_s)
        vals = held.m0r_kgm[np.isfinite(held.m0r_kgm)]
        if vals.size and np.isfinite(held.at(window.t_start_s)):
            first = float(held.at(window.t_start_s))
            later = np.flatnonzero(np.abs(np.log(held.m0r_kgm / first)) > 1e-6)
            if later.size:
                j = int(later[-1])
                return PassSetting(first, LOGGED, float(held.t_s[j]), float(held.m0r_kgm[j]))
            return PassSetting(first, LOGGED)
        if vals.size:  # logged only after the pass began: the first entry holds
            return PassSetting(float(vals[0]), LOGGED)
    if len(settings_of(machine)) > 1:
        return None
    return PassSetting(float(machine.m0r_kgm), MACHINE_FILE)


def nearest_setting(machine, m0r_seen_kgm: float) -> tuple[float, float]:
    """The declared setting nearest (in log) to the moment the drum's scale
    says, and that log distance."""
    settings = settings_of(machine)
    dist = [abs(math.log(m0r_seen_kgm / s)) for s in settings]
    j = int(np.argmin(dist))
    return float(settings[j]), float(dist[j])


def amplitude_step(pts, machine) -> tuple[float, float] | None:
    """A change of setting inside the steady part, from the drum's amplitude:
    ``(time, ratio after / before)``, or None.

    The split that best divides ``log |X1|`` into two flat halves; taken as a
    change where the step is at least :data:`MIN_STEP_LOG` and matches the
    ratio of two declared settings within :data:`MATCH_LOG`.
    """
    settings = machine.m0r_settings_kgm
    if pts is None or len(settings) < 2:
        return None
    ok = pts.usable & ~pts.lifted & np.isfinite(pts.x1_m)
    t, y = pts.t_s[ok], np.log(np.abs(pts.x1_m[ok]))
    if t.size < 20:
        return None
    c = np.cumsum(y)
    n = np.arange(1, t.size)
    left = c[:-1] / n
    right = (c[-1] - c[:-1]) / (t.size - n)
    gain = n * (t.size - n) * (right - left) ** 2  # between-halves sum of squares
    gain[:5] = gain[-5:] = 0.0  # a half of fewer than 5 points is no level
    i = int(np.argmax(gain))
    step = float(right[i] - left[i])
    ratios = [math.log(b / a) for a in settings for b in settings if a != b]
    if abs(step) < MIN_STEP_LOG or min(abs(step - r) for r in ratios) > MATCH_LOG:
        return None
    return 0.5 * float(t[i] + t[i + 1]), math.exp(step)


def pass_machine(machine, setting: PassSetting):
    """The machine the pass's fit works with: ``m0r`` the pass's setting
    (before any change inside it) and the pulse's reference angle at it."""
    if setting.m0r_kgm == machine.m0r_kgm and not machine.phase_ref_rad_settings:
        return machine
    return dataclasses.replace(machine, m0r_kgm=float(setting.m0r_kgm),
                               phase_ref_rad=phase_ref_of(machine, setting.m0r_kgm))


def setting_track_points(pts, setting: PassSetting, file_machine):
    """Track points at the pass's setting: normalized to the setting before a
    change (after it the drum's displacement over ``ratio_after``; within
    :data:`SWITCH_GUARD_S` of it not usable) and, with the phase pulse, turned
    to each setting's reference angle (the tracker took the machine file's).
    ``pts`` itself where neither applies."""
    if pts is None:
        return pts
    ref_file = float(file_machine.phase_ref_rad)
    turn_before = ref_file - phase_ref_of(file_machine, setting.m0r_kgm)
    if not setting.switched:
        if not (pts.phase_absolute and turn_before):
            return pts
        return dataclasses.replace(pts, x1_m=pts.x1_m * np.exp(1j * turn_before))
    after = pts.t_s >= setting.switch_t_s
    near = np.abs(pts.t_s - setting.switch_t_s) < SWITCH_GUARD_S
    turn_after = ref_file - phase_ref_of(file_machine, setting.m0r_after_kgm)
    turn = np.where(after, turn_after, turn_before) * float(pts.phase_absolute)
    factor = np.exp(1j * turn) / np.where(after, setting.ratio_after, 1.0)
    usable = pts.usable & ~near
    return dataclasses.replace(pts, x1_m=np.where(usable, pts.x1_m * factor, np.nan + 0j),
                               usable=usable)

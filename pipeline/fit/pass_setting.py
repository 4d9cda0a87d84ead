"""The amplitude setting of a pass inside its fit (:mod:`.amplitude`): the
setting settled before the fit, and the sweep fit at it, inferring the
setting from the drum's amplitude scale where the log does not say.

``r`` is the pass's row under construction (:class:`.passfit._Row`): its
``row``, ``warn``, ``file_machine``, and the ``setting`` and ``machine``
these functions set.
"""

from __future__ import annotations

import math

import numpy as np

from .amplitude import (
    INFERRED,
    MACHINE_FILE,
    MATCH_LOG,
    PassSetting,
    amplitude_step,
    nearest_setting,
    pass_machine,
    pass_setting,
    settings_of,
)
from .timefit import fit_k1
from .verdict import SCALE_SIGMAS

__all__ = ["force_factors", "settle_setting", "sweep_fit"]


def settle_setting(r, recording, window, pts) -> None:
    """The pass's amplitude setting (:mod:`.amplitude`) and its machine; a
    setting to be inferred from the sweep keeps the machine file's ``m0r``
    until the fit says which (evidence empty)."""
    file_machine = recording.machine
    setting = pass_setting(file_machine, recording.amplitude, window)
    step = None if setting is not None and setting.switched else amplitude_step(pts,
                                                                                file_machine)
    if setting is None:
        m0r = float(file_machine.m0r_kgm)
        setting = PassSetting(m0r, "") if step is None else \
            PassSetting(m0r, "", step[0], m0r * step[1])
    elif step is not None and setting.evidence == MACHINE_FILE:
        r.warn(f"the steady drum amplitude steps by x{step[1]:.2f} at t={step[0]:.1f} s: an "
               "amplitude change the machine file does not declare (automatic amplitude "
               "control or an undeclared setting)")
    r.setting, r.machine = setting, pass_machine(file_machine, setting)
    # a setting still to be inferred has no moment to report until the fit says
    r.row.update(m0r_kgm=setting.m0r_kgm if setting.evidence else math.nan,
                 m0r_evidence=setting.evidence)


def force_factors(setting: PassSetting, segments, names) -> dict[str, float] | None:
    """Per sweep segment, its setting over the one before the change."""
    if not setting.switched:
        return None
    return {n: (setting.ratio_after if 0.5 * (a + b) >= setting.switch_t_s else 1.0)
            for (a, b), n in zip(segments, names, strict=True)}


def _at(r, setting: PassSetting, args: tuple, kwargs: dict):
    """The sweep fit with the pass's machine at ``setting``; ``args`` are
    :func:`.timefit.fit_k1`'s after the machine, up to ``k1_init``."""
    *_, segments, _k1_init = args
    return fit_k1(pass_machine(r.file_machine, setting), *args, **kwargs,
                  force_factors=force_factors(setting, segments, kwargs["segment_names"]))


def _explains(fit, scale_std: float) -> bool:
    """The fit's amplitude scale is what the sensor's gain and ``m0r`` allow."""
    return fit is not None and np.isfinite(fit.scale) \
        and abs(math.log(fit.scale)) <= max(MATCH_LOG, SCALE_SIGMAS * scale_std)


def sweep_fit(r, args: tuple, kwargs: dict):
    """The sweep fit at the pass's setting. Where the setting is to be inferred,
    the declared settings in the order of their distance to what the drum's
    amplitude scale says at the file's ``m0r_kgm`` (the grid's scale before
    any prior, or the fit's), each fitted until one explains the scale within
    its prior. ``(fit, message)``: the message, where not None, says that no
    declared setting explains the drum's amplitude."""
    setting = r.setting
    fit = _at(r, setting, args, kwargs)
    if setting.evidence or fit is None or not np.isfinite(fit.scale):
        return fit, None
    seen = fit.scale * setting.m0r_kgm
    file_machine = r.file_machine
    order = sorted(settings_of(file_machine), key=lambda v: abs(math.log(seen / v)))
    for cand in order:
        after = math.nan
        if setting.switched:  # the step's ratio, matched to the declared settings
            after = nearest_setting(file_machine, cand * setting.ratio_after)[0]
        trial = PassSetting(cand, INFERRED, setting.switch_t_s, after)
        same = cand == setting.m0r_kgm and trial.ratio_after == setting.ratio_after
        got = fit if same else _at(r, trial, args, kwargs)
        if _explains(got, kwargs["scale_std"]):
            r.setting, r.machine = trial, pass_machine(file_machine, trial)
            r.row.update(m0r_kgm=cand, m0r_evidence=INFERRED)
            return got, None
    listed = ", ".join(f"{v:g}" for v in settings_of(file_machine))
    return fit, (f"the drum's amplitude says an eccentric moment of about {seen:.2f} kg m, "
                 f"none of the declared settings ({listed} kg m): automatic amplitude "
                 "control or an undeclared setting; no k1")

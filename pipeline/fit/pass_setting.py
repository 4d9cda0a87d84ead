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
    r.row.update(m0r_kgm=setting.m0r_kgm, m0r_evidence=setting.evidence)


def force_factors(setting: PassSetting, segments, names) -> dict[str, float] | None:
    """Per sweep segment, its setting over the one before the change."""
    if not setting.switched:
        return None
    return {n: (setting.ratio_after if 0.5 * (a + b) >= setting.switch_t_s else 1.0)
            for (a, b), n in zip(segments, names, strict=True)}


def sweep_fit(r, args: tuple, kwargs: dict):
    """The sweep fit at the pass's setting. Where the setting is to be inferred,
    the declared setting nearest to what the drum's amplitude scale says (the
    grid's scale before any prior, or the fit's), and the fit again at it.
    ``(fit, message)``: the message, where not None, says that no declared
    setting explains the drum's amplitude."""
    setting = r.setting
    fit = fit_k1(r.machine, *args, **kwargs,
                 force_factors=force_factors(setting, args[6], kwargs["segment_names"]))
    if setting.evidence or fit is None or not np.isfinite(fit.scale):
        return fit, None
    seen = fit.scale * setting.m0r_kgm
    file_machine = r.file_machine
    best, dist = nearest_setting(file_machine, seen)
    if dist > max(MATCH_LOG, 4.0 * kwargs["scale_std"]):
        listed = ", ".join(f"{v:g}" for v in settings_of(file_machine))
        return fit, (f"the drum's amplitude says an eccentric moment of about {seen:.2f} kg m, "
                     f"none of the declared settings ({listed} kg m): automatic amplitude "
                     "control or an undeclared setting; no k1")
    after = math.nan
    if setting.switched:  # the step's ratio, matched to the declared settings
        after = nearest_setting(file_machine, best * setting.ratio_after)[0]
    r.setting = PassSetting(best, INFERRED, setting.switch_t_s, after)
    r.machine = pass_machine(file_machine, r.setting)
    r.row.update(m0r_kgm=best, m0r_evidence=INFERRED)
    if best == setting.m0r_kgm and r.setting.ratio_after == setting.ratio_after:
        return fit, None  # the fit was already at this setting
    return fit_k1(r.machine, *args, **kwargs,
                  force_factors=force_factors(r.setting, args[6],
                                               kwargs["segment_names"])), None

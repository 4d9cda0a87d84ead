"""What a converged fit may claim: ``ok``, ``model_misfit`` or
``not_identifiable``, with the ``k1`` and the interval the status allows.

- The amplitude scale against the physics: the drum's amplitude must match
  ``m0r omega^2 / m1`` within what the tolerances allow. Far off (a factor
  beyond ``UNIT_FACTOR``) the samples are in another unit or the machine file
  is not this machine's: no ``k1``. Beyond ``SCALE_SIGMAS`` of the prior the
  sensor or the machine file is wrong: ``model_misfit``.
- Identifiability is judged on the pass's own part of the uncertainty (noise
  and tracking), not on the machine's, which no data can shrink.
- Goodness of fit and the agreement of run-up and run-down (:mod:`.adequacy`).
  Ends that disagree beyond their intervals, yet both inside the pass's
  interval, leave the pass ``ok`` with a warning: one ``k1`` then honestly
  covers both. Beyond it the pass is ``model_misfit`` and its interval spans
  both ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.priors import Z95
from ..results.fit import K1Fit

#: A scale beyond this factor either way is a unit or a machine-file mistake.
UNIT_FACTOR = 1.6
#: Prior standard deviations beyond which the scale says the sensor's gain, m0r
#: or m1 are wrong.
SCALE_SIGMAS = 4.0
#: Relative 1-sigma of the pass's own part above which ``k1`` is not determined.
MAX_K1_REL_STD = 0.05
#: Standard deviations of the ends' difference beyond which they disagree.
ENDS_SIGMAS = 3.0
G_MPS2 = 9.80665


@dataclass(frozen=True)
class Verdict:
    """Status, message, the ``k1`` interval to report (None: no ``k1``) and
    warnings for the row."""

    status: str
    message: str
    interval: tuple[float, float, float] | None
    warnings: tuple[str, ...] = ()


def _unit_message(scale: float) -> str:
    if scale < 1.0:
        ratio = 1.0 / scale
        hint = " (are they in g?)" if abs(ratio / G_MPS2 - 1) < 0.15 else ""
        return (f"the drum's samples are about {ratio:.1f} x too small against m0r omega^2 / m1 "
                f"of the machine file{hint}; no k1 from them")
    hint = " (is the sensitivity or the unit wrong?)" if scale > 5 else ""
    return (f"the drum's samples are about {scale:.1f} x too large against m0r omega^2 / m1 of "
            f"the machine file{hint}; no k1 from them")


def _ends(fit: K1Fit):
    up, down = fit.ends.get("up"), fit.ends.get("down")
    return up, down, float(fit.ends.get("z", math.nan))


def judge_fit(fit: K1Fit, scale_std: float, near_s: float, min_near_s: float) -> Verdict:
    """The status a converged-or-not fit allows (see the module notes)."""
    k1 = fit.k1_n_per_m
    full = (k1, fit.k1_low_n_per_m, fit.k1_high_n_per_m)
    s = fit.scale
    if not (1.0 / UNIT_FACTOR <= s <= UNIT_FACTOR):
        return Verdict("model_misfit", _unit_message(s), None)
    pass_std = fit.budget.get("pass", fit.k1_rel_std)
    if not fit.converged:
        return Verdict("not_identifiable", "the fit did not converge", None)
    if near_s < min_near_s:
        return Verdict("not_identifiable", f"the sweep spent only {near_s:.2f} s near the "
                                           "resonance", full if np.all(np.isfinite(full))
                       else None)
    if pass_std > MAX_K1_REL_STD:
        return Verdict("not_identifiable", f"the data determine k1 only to "
                                           f"+-{100 * Z95 * pass_std:.0f} %",
                       full if np.all(np.isfinite(full)) else None)
    warnings = []
    if scale_std > 0 and abs(math.log(s)) > SCALE_SIGMAS * scale_std:
        return Verdict("model_misfit", (
            f"the drum's amplitude is {100 * (s - 1):+.0f} % off what m0r omega^2 / m1 of the "
            "machine file give: the accelerometer's sensitivity, m0r or m1 is wrong"), full)
    up, down, z = _ends(fit)
    if up is not None and down is not None and np.isfinite(z) and z > ENDS_SIGMAS:
        lo, hi = min(up[1], down[1], full[1]), max(up[2], down[2], full[2])
        covered = full[1] <= min(up[0], down[0]) and max(up[0], down[0]) <= full[2]
        text = (f"run-up gives k1 = {up[0] / 1e6:.1f} MN/m, run-down {down[0] / 1e6:.1f} MN/m, "
                f"{z:.1f} standard deviations apart: the soil varies along the lane")
        if not covered:
            return Verdict("model_misfit", text, (k1, lo, hi))
        warnings.append(text + " (both inside the pass's interval)")
    if fit.gof_ratio > fit.gof_limit:
        grow = math.sqrt(fit.gof_ratio)
        lo = k1 * (fit.k1_low_n_per_m / k1) ** grow
        hi = k1 * (fit.k1_high_n_per_m / k1) ** grow
        if up is not None and down is not None:
            lo, hi = min(lo, up[1], down[1]), max(hi, up[2], down[2])
        return Verdict("model_misfit", (
            f"the model with this machine file does not reproduce the drum's response: "
            f"residuals {fit.gof_ratio:.1f} x what the measured noise and the tolerances "
            "explain: the machine file or the sensors are wrong, or the drum left the soil in "
            "the resonance crossing"), (k1, lo, hi),
            tuple(warnings))
    return Verdict("ok", "", full, tuple(warnings))

"""One-sided priors of the machine as it really is: the mass that vibrates with
the drum and the latency of the eccentric's phase pulse.

A spec sheet's ``m1`` is the drum assembly as built. What really moves with the
drum on site only ever adds to it: soil carried along under the drum, the
drum's share of the rubber buffers and of the frame parts on the drum's side
of them (bearings, vibrator motor, yoke). A pulse pickup and its logger only
ever stamp the pulse late: the proximity switch's response, the input filter
and the time stamp of the sample or interrupt. Neither is a symmetric
tolerance about the declared value, so where the machine file does not declare
them (``m1_kg_tol``, ``phase_pulse_delay_s`` / ``phase_pulse_delay_s_tol``),
each is taken as a uniform excess on ``[0, upper]``: its mean as an offset,
its standard deviation as the spread (``docs/method.md`` gives the figures and
their grounds).

``k1`` is reported at the file's ``m1``, the one mass a spec sheet states and
the least the drum can carry; the excess only raises the upper bound of its
interval (:func:`widened_high`). A pulse delay is estimated from the sweeps
where a recording has them, so its prior is for the recordings without.

A declared ``m1_kg_tol`` says the vibrating mass was measured (a hung-drum
test, a weighed vibrating assembly): ``m1`` is then taken as declared, under
that tolerance alone. A declared delay (or its tolerance) is taken likewise.
"""

from __future__ import annotations

import math

import numpy as np

#: Upper end of the vibrating mass's excess over the spec sheet's ``m1``
#: (relative): soil dragged along and the drum-side parts of the mounts.
VIBRATING_MASS_EXCESS_MAX = 0.08
#: Upper end of an undeclared pulse latency (s): pickups and loggers of 0 to
#: 1 ms (a proximity switch's 0.1-0.5 ms, a 1 kHz logger's sample, an input filter).
PULSE_DELAY_MAX_S = 1.0e-3

#: The two-sided normal 95 % quantile.
Z95 = 1.959963984540054

__all__ = ["PULSE_DELAY_MAX_S", "VIBRATING_MASS_EXCESS_MAX", "Z95", "pulse_delay_prior",
           "pulse_latency_floor", "vibrating_mass_excess", "widened_high"]


def _uniform(upper: float) -> tuple[float, float]:
    """Mean and standard deviation of a uniform distribution on ``[0, upper]``."""
    return 0.5 * upper, upper / math.sqrt(12.0)


def _declared(machine, key: str) -> bool:
    return any(k == key for k, _ in machine.tolerances)


def vibrating_mass_excess(machine) -> tuple[float, float]:
    """Mean and standard deviation (relative) of the vibrating mass's excess
    over the file's ``m1``: none where ``m1_kg_tol`` is declared, else a
    uniform excess up to :data:`VIBRATING_MASS_EXCESS_MAX`.

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> [round(v, 4) for v in vibrating_mass_excess(Machine.paper())]
    [0.04, 0.0231]
    """
    if _declared(machine, "m1_kg_tol"):
        return 0.0, 0.0
    return _uniform(VIBRATING_MASS_EXCESS_MAX)


def widened_high(k1_n_per_m: float, high_n_per_m: float, machine) -> float:
    """The upper 95 % bound of ``k1`` with the vibrating mass's excess in it.

    The data fix ``k1 / m1`` plus the mounts' share: ``k1 = m1 omega_n^2 - k2``
    near the drum-soil mode, so ``d ln k1 / d ln m1 = 1 + k2 / k1`` (``g``). An
    excess ``delta >= 0`` of the vibrating mass can only raise the true
    ``k1`` over the one fitted at the file's ``m1``: the lower bound stands and
    the upper one moves to ``exp(g mean + sqrt(u^2 + (Z g sd)^2))`` times
    ``k1``, ``u`` its log half-width before. Works on arrays too.

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> round(widened_high(2e7, 2e7 * 1.043, Machine.paper()) / 2e7, 3)
    1.111
    """
    mean, sd = vibrating_mass_excess(machine)
    if mean == 0.0 and sd == 0.0:
        return high_n_per_m
    k = np.asarray(k1_n_per_m, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = 1.0 + machine.k2_n_per_m / k
        u = np.log(np.asarray(high_n_per_m, float) / k)
        out = k * np.exp(g * mean + np.sqrt(u * u + (Z95 * g * sd) ** 2))
    return float(out) if out.ndim == 0 else out


def pulse_delay_prior(machine) -> tuple[float, float]:
    """The phase pulse's delay behind the true instant (s) and its 1-sigma (s).

    Declared (``phase_pulse_delay_s`` not 0, or its tolerance given): as
    declared. Otherwise the mean and spread of a uniform latency on
    ``[0, PULSE_DELAY_MAX_S]``: 0.5 ms and 0.29 ms, 7.6 and 4.4 degrees at
    42 Hz.

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> d, sd = pulse_delay_prior(Machine.paper())
    >>> round(d * 1e3, 3), round(sd * 1e3, 3)
    (0.5, 0.289)
    """
    if machine.phase_pulse_delay_s != 0.0 or _declared(machine, "phase_pulse_delay_s_tol"):
        return float(machine.phase_pulse_delay_s), float(machine.tolerance("phase_pulse_delay_s"))
    return _uniform(PULSE_DELAY_MAX_S)


def pulse_latency_floor(machine) -> float:
    """The least delay (s) still to take off the pulse beyond the file's
    ``phase_pulse_delay_s``: 0 where none is declared (a pickup stamps late,
    never early), minus the declared tolerance's 95 % reach where one is.

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> pulse_latency_floor(Machine.paper())
    0.0
    """
    if machine.phase_pulse_delay_s != 0.0 or _declared(machine, "phase_pulse_delay_s_tol"):
        return -Z95 * float(machine.tolerance("phase_pulse_delay_s"))
    return 0.0

"""Standard uncertainties of the machine file and the sensors: their meaning
and the defaults used where a machine file declares none.

Contract v2 lets a machine file (or ``roller`` record) declare ``<key>_tol``
for any key, and ``drum_gain_tol`` / ``frame_gain_tol`` for the
accelerometers' sensitivity. Their kind follows the key:

- ``relative``: masses, stiffnesses, ``m0r`` and gains; ``0.02`` is a 1-sigma
  of 2 % of the value. ``m0r_kgm_tol`` applies to every moment of the
  amplitude settings (``m0r_settings_kgm``, contract v3), as
  ``phase_ref_rad_tol`` does to every angle of ``phase_ref_rad_settings``:
  the list keys have no ``_tol`` keys of their own.
- ``log``: damping, a factor's natural-log standard deviation; ``0.5`` means
  the true value lies within x/÷ 1.65 of the stated one at 1 sigma.
- ``absolute``: lengths, angles, delays and offsets, in the key's own unit.

The defaults are what a manufacturer's spec sheet and a field-mounted
accelerometer give (``docs/method.md`` justifies each); a calibrated machine
file declares smaller ones and narrows every ``k1`` interval accordingly.
"""

from __future__ import annotations

import dataclasses
import math

#: Kind of each key's tolerance.
RELATIVE = "relative"
LOG = "log"
ABSOLUTE = "absolute"

#: key -> (kind, default 1-sigma). Keys without a physical tolerance (ranges,
#: top speed) default to 0.
DEFAULTS: dict[str, tuple[str, float]] = {
    # the drum's mass from the spec sheet's axle loads: weighed, +-2 % (1 sigma)
    "m1_kg": (RELATIVE, 0.02),
    # chassis plus traction group, from operating weight minus the drum
    "m2_kg": (RELATIVE, 0.03),
    # pitch inertia and coupling: from a CAD model or an estimate, seldom weighed
    "m3_kgm2": (RELATIVE, 0.10),
    "m23_kgm": (RELATIVE, 0.10),
    # rubber mounts: +-5 Shore of hardness and temperature give +-15-20 %
    "k2_n_per_m": (RELATIVE, 0.10),
    # tyres: inflation pressure and load
    "k3_n_per_m": (RELATIVE, 0.10),
    # the eccentric's static moment: machined, spec sheets quote it to a few %
    "m0r_kgm": (RELATIVE, 0.02),
    # rubber and tyre damping are known to a factor of about 1.6
    "c2_ns_per_m": (LOG, 0.5),
    "c3_ns_per_m": (LOG, 0.5),
    # geometry from the general-arrangement drawing
    "a_m": (ABSOLUTE, 0.02),
    "b_m": (ABSOLUTE, 0.02),
    # a field-mounted piezoelectric accelerometer: calibration, mounting,
    # temperature and cable together, about 2 % (1 sigma)
    "drum_gain": (RELATIVE, 0.02),
    "frame_gain": (RELATIVE, 0.02),
    # the phase pulse: a proximity switch's trigger angle and the logger's
    # time stamp
    "phase_ref_rad": (ABSOLUTE, 0.01),
    "phase_pulse_delay_s": (ABSOLUTE, 20e-6),
    # the antenna's offset, measured on the machine with a tape
    "antenna_forward_m": (ABSOLUTE, 0.05),
    "antenna_left_m": (ABSOLUTE, 0.05),
    "drum_width_m": (ABSOLUTE, 0.01),
    "drum_radius_m": (ABSOLUTE, 0.01),
}


def tolerance_kind(key: str) -> str:
    """``relative``, ``log`` or ``absolute`` for a machine or sensor key."""
    return DEFAULTS.get(key, (ABSOLUTE, 0.0))[0]


def default_tolerance(key: str) -> float:
    """The default 1-sigma of ``key`` (0 for keys without one).

    Examples
    --------
    >>> default_tolerance("m1_kg"), default_tolerance("c2_ns_per_m")
    (0.02, 0.5)
    """
    return DEFAULTS.get(key, (ABSOLUTE, 0.0))[1]


def scale_tolerance(machine) -> float:
    """Relative 1-sigma of the drum's amplitude scale against the machine file:
    the drum accelerometer's gain and ``m0r`` enter as one factor.

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> round(scale_tolerance(Machine.paper()), 4)
    0.0283
    """
    return float(math.hypot(machine.tolerance("drum_gain"), machine.tolerance("m0r_kgm")))


def perturbed_value(value: float, key: str, step: float) -> float:
    """``value`` of ``key`` moved by ``step`` of its tolerance's kind: a
    relative step, a log-factor step or an absolute one (for sensitivities).

    Examples
    --------
    >>> perturbed_value(2000.0, "m1_kg", 0.01), perturbed_value(1.0, "a_m", 0.01)
    (2020.0, 1.01)
    """
    kind = tolerance_kind(key)
    if kind == LOG:
        return float(value * math.exp(step))
    if kind == ABSOLUTE:
        return float(value + step)
    return float(value * (1.0 + step))


def calibrated(machine, **sigmas: float):
    """``machine`` with every tolerance declared 0 (a calibrated machine file
    and sensors), or ``sigmas`` where given (``m1_kg=0.005``).

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> calibrated(Machine.paper()).tolerance("m1_kg")
    0.0
    """
    keys = [k for k in DEFAULTS if k not in ("drum_gain", "frame_gain")]
    tols = {k + "_tol": 0.0 for k in keys}
    tols.update(drum_gain_tol=0.0, frame_gain_tol=0.0)
    for k, v in sigmas.items():
        tols[k if k.endswith("_tol") else k + "_tol"] = float(v)
    return dataclasses.replace(machine, tolerances=tuple(sorted(tols.items())))


#: The keys the static drum load depends on (:attr:`Machine.static_drum_load_n`).
STATIC_LOAD_KEYS = ("m1_kg", "m2_kg", "m23_kgm", "a_m", "b_m")


def static_load_tolerance(machine) -> float:
    """1-sigma of ``log W``, the static drum load, from the tolerances of the
    masses and the geometry it is made of (first order, independent keys).

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> round(static_load_tolerance(Machine.paper()), 4)
    0.0226
    """
    w0 = machine.static_drum_load_n
    var = 0.0
    for key in STATIC_LOAD_KEYS:
        s = machine.tolerance(key)
        if s:
            moved = dataclasses.replace(machine, **{key: perturbed_value(getattr(machine, key),
                                                                         key, s)})
            var += math.log(moved.static_drum_load_n / w0) ** 2
    return float(math.sqrt(var))

"""Checks of the machine parameters: every problem found, each named.

Two kinds, both reported all at once (one :class:`MachineError` listing every
key, value and reason):

- physical, on every :class:`~pipeline.model.Machine`: finite numbers;
  masses, stiffnesses, lengths and the eccentric moment > 0; damping >= 0;
  the chassis the lumped masses imply must exist: ``m = m2 - m23/b > 0``
  (``m' = m23/b`` is the traction group) and ``J = m3 - m23*b > 0`` (``J =
  m3 - m' b^2``), which also makes the mass matrix positive definite;
- plausible for a roller (:data:`PLAUSIBLE`), on what a machine file or a
  ``roller`` record declares: orders of magnitude no roller leaves, so that a
  misprint (a unit off by 1000, a key's value in another key) is caught
  before it becomes a stiffness.
"""

from __future__ import annotations

import math
from collections.abc import Mapping


class MachineError(ValueError):
    """Invalid or missing machine parameters; the message names every key and value.

    ``key``, ``value`` and ``reason`` are those of the first problem;
    ``problems`` lists all of them as ``(key, value, reason)``.
    """

    def __init__(self, key: str, value: object, reason: str, where: str = "",
                 problems: tuple[tuple[str, object, str], ...] = ()):
        self.key = key
        self.value = value
        self.reason = reason
        self.where = where
        self.problems = tuple(problems) or ((key, value, reason),)
        loc = f"{where}: " if where else ""
        if len(self.problems) == 1:
            text = f"machine parameter {key!r} = {value!r}: {reason}"
        else:
            text = f"{len(self.problems)} machine parameter errors: " + "; ".join(
                f"{k!r} = {v!r}: {r}" for k, v, r in self.problems)
        super().__init__(loc + text)

    @classmethod
    def of(cls, problems: list[tuple[str, object, str]], where: str = "") -> MachineError:
        """One error listing every problem (the first gives ``key``)."""
        key, value, reason = problems[0]
        return cls(key, value, reason, where, tuple(problems))


def _number(key: str, value: object, where: str) -> float:
    if isinstance(value, bool):
        raise MachineError(key, value, "expected a number, got a boolean", where)
    if isinstance(value, int | float):
        out = float(value)
    elif isinstance(value, str):
        try:
            out = float(value.strip())
        except ValueError:
            raise MachineError(key, value, "not a decimal number", where) from None
    else:
        raise MachineError(key, value, f"expected a number, got {type(value).__name__}", where)
    if not math.isfinite(out):
        raise MachineError(key, value, "not a finite number", where)
    return out


def _collect(key: str, value: object, problems: list) -> float | None:
    """``value`` as a float, or None with its problem added to ``problems``."""
    try:
        return _number(key, value, "")
    except MachineError as err:
        problems.append((key, value, err.reason))
        return None


#: Plausible ranges of what a machine file declares (inclusive; SI units),
#: wide enough for a walk-behind plate-drum roller and the heaviest soil
#: compactors (about 0.5 to 30 t).
PLAUSIBLE: dict[str, tuple[float, float]] = {
    "m1_kg": (10.0, 1e5),  # the drum: 100 kg to 15 t in practice
    "m2_kg": (10.0, 1e6),
    "m3_kgm2": (0.1, 1e8),
    "m23_kgm": (1e-3, 1e7),
    # rubber mounts and tyres: 1e5 to 1e8 in practice; no lower bound but > 0,
    # since a soft mount (a drum decoupled from the chassis) is a useful model
    "k2_n_per_m": (0.0, 1e10),
    "k3_n_per_m": (0.0, 1e10),
    "a_m": (0.01, 50.0),
    "b_m": (0.01, 50.0),
    "m0r_kgm": (1e-4, 1e3),  # eccentric moment: 0.01 to 20 kg m
    "c2_ns_per_m": (0.0, 1e9),
    "c3_ns_per_m": (0.0, 1e9),
    "drum_range_mps2": (1.0, 1e6),
    "frame_range_mps2": (1.0, 1e6),
    "rpm_max": (10.0, 1e5),
    "phase_ref_rad": (-2 * math.pi, 2 * math.pi),
    "phase_pulse_delay_s": (-1.0, 1.0),
    "antenna_forward_m": (-100.0, 100.0),
    "antenna_left_m": (-100.0, 100.0),
    "drum_width_m": (0.05, 10.0),
    "drum_radius_m": (0.05, 5.0),
}
#: Largest standard uncertainty believed, by kind: relative (100 %), log (a
#: factor of e^5), absolute (any).
MAX_TOL = {"relative": 1.0, "log": 5.0, "absolute": math.inf}


def physical_problems(v: Mapping[str, float]) -> list[tuple[str, object, str]]:
    """What makes the lumped masses impossible (``v``: the numbers, all finite
    and positive where they must be)."""
    out: list[tuple[str, object, str]] = []
    m2, m3, m23, b = v["m2_kg"], v["m3_kgm2"], v["m23_kgm"], v["b_m"]
    # "not > 0", and m23 * m23 rather than m23**2 (which raises OverflowError on a
    # float beyond 1e154): huge values give inf or NaN here, never an exception
    chassis = m2 - m23 / b
    if not chassis > 0:
        out.append(("m23_kgm", m23, f"implies a chassis mass m = m2 - m23/b = {chassis:.6g} kg "
                    f"(traction group m' = m23/b = {m23 / b:.6g} kg of m2 = {m2:.6g} kg); "
                    "must be > 0"))
    inertia = m3 - m23 * b
    if not inertia > 0:
        out.append(("m23_kgm", m23, f"implies a chassis pitch inertia J = m3 - m23*b = "
                    f"{inertia:.6g} kg m^2 (m3 = {m3:.6g} kg m^2); must be > 0"))
    det = m2 * m3 - m23 * m23
    if not det > 0:
        out.append(("m23_kgm", m23, f"mass matrix not positive definite: m2*m3 - m23^2 = "
                    f"{det:.6g} kg^2 m^2 must be > 0"))
    return out


def plausibility_problems(values: Mapping[str, float],
                          tolerances: Mapping[str, tuple[str, float]]
                          ) -> list[tuple[str, object, str]]:
    """Values outside :data:`PLAUSIBLE` and tolerances beyond :data:`MAX_TOL`.

    ``tolerances``: key -> (kind, value).
    """
    out: list[tuple[str, object, str]] = []
    for key, v in values.items():
        lo, hi = PLAUSIBLE.get(key, (-math.inf, math.inf))
        if not lo <= v <= hi:
            out.append((key, v, f"outside the plausible range for a roller, {lo:g} to {hi:g}"))
    for key, (kind, v) in tolerances.items():
        if v > MAX_TOL.get(kind, math.inf):
            out.append((key, v, f"a {kind} standard uncertainty above {MAX_TOL[kind]:g} is "
                        "not believable"))
    return out

"""Machine parameters of the 3-DOF roller, validated.

The lumped parameters follow the corrected model of Bratu (see
``docs/paper_errata.md``): ``m2 = m + m'``, ``m3 = J + m' b^2``,
``m23 = m' b``, where ``m`` is the chassis, ``m'`` the traction group at the
rear point I3 and ``J`` the chassis pitch inertia about its centre of mass C.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

from .machine_checks import (
    MachineError,
    _collect,
    _number,
    physical_problems,
    plausibility_problems,
)
from .machine_lists import collect_lists, list_plausibility, list_text
from .tolerances import default_tolerance, tolerance_kind

G_MPS2 = 9.80665

#: Contract metadata key for each field (``roller`` MCAP metadata record,
#: ``[machine]`` table of a machine file).
CONTRACT_KEYS = {
    "m1_kg": "m1_kg",
    "m2_kg": "m2_kg",
    "m3_kgm2": "m3_kgm2",
    "m23_kgm": "m23_kgm",
    "k2_n_per_m": "k2_n_per_m",
    "k3_n_per_m": "k3_n_per_m",
    "a_m": "a_m",
    "b_m": "b_m",
    "m0r_kgm": "m0r_kgm",
    "c2_ns_per_m": "c2_ns_per_m",
    "c3_ns_per_m": "c3_ns_per_m",
}
REQUIRED_KEYS = tuple(k for k in CONTRACT_KEYS if not k.startswith(("c2", "c3")))
OPTIONAL_KEYS = ("c2_ns_per_m", "c3_ns_per_m")
#: Optional v2 keys and their value when absent: sensor ranges and the vibrator's
#: top speed (NaN: not declared), the phase pulse's reference angle and delay,
#: the drum centre relative to the GNSS antenna, the drum's footprint.
V2_KEYS = {
    "drum_range_mps2": math.nan,
    "frame_range_mps2": math.nan,
    "rpm_max": math.nan,
    "phase_ref_rad": 0.0,
    "phase_pulse_delay_s": 0.0,
    "antenna_forward_m": 0.0,
    "antenna_left_m": 0.0,
    "drum_width_m": math.nan,
    "drum_radius_m": math.nan,
    # v3: the drum accelerometer's mounting resonance (bracket) and its Q, the
    # logger's anti-alias low-pass (Butterworth) on the accelerometers
    "drum_sensor_resonance_hz": math.nan,
    "drum_sensor_q": math.nan,
    "logger_lowpass_hz": math.nan,
    "logger_lowpass_order": math.nan,
}
#: v3 keys holding a list: the eccentric moments of the amplitude settings and
#: the phase pulse's reference angle at each (in the order of the moments);
#: read and checked by :mod:`pipeline.model.machine_lists`. They have no
#: ``_tol`` keys of their own: ``m0r_kgm_tol`` (relative) applies to every
#: moment, ``phase_ref_rad_tol`` to every angle.
LIST_KEYS = ("m0r_settings_kgm", "phase_ref_rad_settings")
#: v2 keys of the accelerometers' relative sensitivity uncertainty.
SENSOR_TOL_KEYS = ("drum_gain_tol", "frame_gain_tol")
#: Suffix of a declared standard uncertainty (``m1_kg_tol``).
TOL_SUFFIX = "_tol"
#: Every key a ``roller`` record or ``[machine]`` table may hold.
KNOWN_KEYS = (("machine_id",) + tuple(CONTRACT_KEYS) + tuple(V2_KEYS) + LIST_KEYS
              + SENSOR_TOL_KEYS
              + tuple(k + TOL_SUFFIX for k in (*CONTRACT_KEYS, *V2_KEYS)))


@dataclass(frozen=True)
class Machine:
    """Lumped parameters of the roller model, SI units.

    Parameters
    ----------
    m1_kg : float
        Vibrating drum mass ``m1`` (kg).
    m2_kg : float
        ``m~2 = m + m'``, chassis plus traction group (kg).
    m3_kgm2 : float
        ``m~3 = J + m' b^2`` (kg m^2).
    m23_kgm : float
        ``m~23 = m' b``, inertial coupling of vertical and pitch motion (kg m).
    k2_n_per_m, k3_n_per_m : float
        Drum-mount and tyre stiffness (N/m).
    a_m, b_m : float
        Distances from the chassis centre of mass C to the mount point I2
        (front) and the tyre point I3 (rear) (m).
    m0r_kgm : float
        Eccentric moment ``m0 r`` of the vibrator (kg m).
    c2_ns_per_m, c3_ns_per_m : float, optional
        Viscous damping of mounts and tyres (N s/m), default 0.
    drum_range_mps2, frame_range_mps2, rpm_max : float, optional
        Sensor ranges (m/s^2) and the vibrator's top speed (rpm); NaN when not
        declared.
    phase_ref_rad, phase_pulse_delay_s : float, optional
        Eccentric angle at which the phase pulse fires (rad) and the pulse's
        delay behind it (s); default 0.
    antenna_forward_m, antenna_left_m : float, optional
        Drum centre ahead of and left of the GNSS antenna (m); default 0.
    drum_width_m, drum_radius_m : float, optional
        The drum's footprint (m); NaN when not declared.
    drum_sensor_resonance_hz, drum_sensor_q : float, optional
        The drum accelerometer's mounting resonance (Hz) and quality factor;
        NaN when not declared (v3).
    logger_lowpass_hz, logger_lowpass_order : float, optional
        The logger's anti-alias Butterworth low-pass on the accelerometers:
        cut-off (Hz) and order; NaN when not declared (v3).
    m0r_settings_kgm, phase_ref_rad_settings : tuple of float, optional
        The eccentric moments of the amplitude settings (kg m) and the pulse's
        reference angle at each (rad), in the same order; empty when not
        declared (v3). Each moment is > 0; the angles, when given, are as many
        as the moments. The relative ``m0r_kgm_tol`` applies to every moment,
        ``phase_ref_rad_tol`` to every angle.
    tolerances : tuple of (str, float), optional
        Declared standard uncertainties, ``(key, value)`` with ``key`` a
        ``<key>_tol`` or sensor-gain key; see :mod:`pipeline.model.tolerances`
        for their meaning and the defaults of undeclared ones.
    machine_id : str, optional
        Free text; never used as a file name.

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> m = Machine.paper()
    >>> m.m1_kg, m.m23_kgm
    (2000.0, 1000.0)
    >>> round(m.static_drum_load_n / 1e3, 1)
    45.8
    """

    m1_kg: float
    m2_kg: float
    m3_kgm2: float
    m23_kgm: float
    k2_n_per_m: float
    k3_n_per_m: float
    a_m: float
    b_m: float
    m0r_kgm: float
    c2_ns_per_m: float = 0.0
    c3_ns_per_m: float = 0.0
    drum_range_mps2: float = math.nan
    frame_range_mps2: float = math.nan
    rpm_max: float = math.nan
    phase_ref_rad: float = 0.0
    phase_pulse_delay_s: float = 0.0
    antenna_forward_m: float = 0.0
    antenna_left_m: float = 0.0
    drum_width_m: float = math.nan
    drum_radius_m: float = math.nan
    drum_sensor_resonance_hz: float = math.nan
    drum_sensor_q: float = math.nan
    logger_lowpass_hz: float = math.nan
    logger_lowpass_order: float = math.nan
    m0r_settings_kgm: tuple[float, ...] = ()
    phase_ref_rad_settings: tuple[float, ...] = ()
    tolerances: tuple[tuple[str, float], ...] = ()
    machine_id: str = ""

    def __post_init__(self) -> None:
        where = f"machine {self.machine_id!r}" if self.machine_id else ""
        problems: list[tuple[str, object, str]] = []
        self._check_v2(problems)
        self._check_lists(problems)
        ok = True
        for f in fields(self):
            if f.name in ("machine_id", "tolerances", *LIST_KEYS) or f.name in V2_KEYS:
                continue
            v = _collect(f.name, getattr(self, f.name), problems)
            if v is None:
                ok = False
                continue
            object.__setattr__(self, f.name, v)
            if f.name in OPTIONAL_KEYS:
                if v < 0:
                    problems.append((f.name, v, "damping must be >= 0"))
            elif v <= 0:
                problems.append((f.name, v, "must be > 0"))
                ok = False
        if ok:
            problems += physical_problems({k: getattr(self, k) for k in REQUIRED_KEYS})
        if problems:
            raise MachineError.of(problems, where)

    def _check_v2(self, problems: list) -> None:
        for key, absent in V2_KEYS.items():
            v = getattr(self, key)
            if isinstance(v, float) and math.isnan(v) and math.isnan(absent):
                continue
            v = _collect(key, v, problems)
            if v is None:
                continue
            object.__setattr__(self, key, v)
            if key.endswith(("_range_mps2", "_max", "_width_m", "_radius_m", "_hz", "_q",
                             "_order")) and v <= 0:
                problems.append((key, v, "must be > 0"))
        tols = []
        for key, value in self.tolerances:
            v = _collect(key, value, problems)
            if v is None:
                continue
            if v < 0:
                problems.append((key, v, "a standard uncertainty must be >= 0"))
            tols.append((str(key), v))
        object.__setattr__(self, "tolerances", tuple(sorted(tols)))

    def _check_lists(self, problems: list) -> None:
        """The amplitude settings as tuples of floats, checked."""
        lists = collect_lists({k: getattr(self, k) for k in LIST_KEYS}, problems)
        for key in LIST_KEYS:
            object.__setattr__(self, key, lists.get(key, ()))

    def tolerance(self, key: str) -> float:
        """The standard uncertainty of ``key`` (``m1_kg``, ``drum_gain``, ...):
        declared, else the documented default (:mod:`pipeline.model.tolerances`)."""
        name = key if key in SENSOR_TOL_KEYS else key + TOL_SUFFIX
        for k, v in self.tolerances:
            if k == name:
                return v
        return default_tolerance(key)

    # -- constructors ---------------------------------------------------------
    @classmethod
    def from_mapping(cls, values: Mapping[str, object], where: str = "") -> Machine:
        """Build from contract keys (``roller`` metadata or ``[machine]`` table).

        Values may be numbers or decimal strings; the list keys (:data:`LIST_KEYS`)
        TOML lists, lists or tuples, or comma-separated decimal strings
        (``"2.0,1.0"``). Unknown keys are ignored, as the
        contract asks. Every problem is reported at once, in one
        :class:`MachineError`: a missing required key, a value that is not a
        finite number, a physical impossibility (a negative chassis mass or
        pitch inertia), and a value outside the plausible range for a roller
        (:data:`pipeline.model.machine_checks.PLAUSIBLE`).
        """
        problems: list[tuple[str, object, str]] = []
        kwargs: dict[str, object] = {}
        for key in REQUIRED_KEYS:
            if key not in values or values[key] is None or values[key] == "":
                problems.append((key, values.get(key), "missing"))
            elif (v := _collect(key, values[key], problems)) is not None:
                kwargs[key] = v
        for key in OPTIONAL_KEYS + tuple(V2_KEYS):
            if key in values and values[key] not in (None, ""):
                if (v := _collect(key, values[key], problems)) is not None:
                    kwargs[key] = v
        lists = collect_lists(values, problems)
        if all(math.isfinite(v) for entries in lists.values() for v in entries):
            kwargs.update(lists)  # else the Machine is built only for its other problems
        tols = {}
        for k in (k for k in KNOWN_KEYS if k.endswith(TOL_SUFFIX)):
            if k in values and values[k] not in (None, ""):
                if (v := _collect(k, values[k], problems)) is not None:
                    tols[k] = v
        kwargs["tolerances"] = tuple(tols.items())
        mid = values.get("machine_id", "")
        kwargs["machine_id"] = "" if mid is None else str(mid)
        numbers = {k: v for k, v in kwargs.items() if isinstance(v, float)}
        machine = None
        if not any(p[0] in REQUIRED_KEYS for p in problems):
            try:
                machine = cls(**kwargs)  # type: ignore[arg-type]
            except MachineError as err:
                problems = _merged(problems, err.problems)
        else:  # no Machine to check: the signs at least
            problems += [(k, v, "must be > 0") for k, v in numbers.items()
                         if k in REQUIRED_KEYS and v <= 0]
        # a key whose own value is wrong (not a number, not > 0) is named once
        named = {k for k, _, r in problems if not r.startswith(("implies", "mass matrix"))}
        problems += [p for p in plausibility_problems(numbers, {
            k: (tolerance_kind(k.removesuffix(TOL_SUFFIX)), v) for k, v in tols.items()})
            if p[0] not in named]
        problems += list_plausibility(lists)
        if machine is not None and not problems:
            return machine
        raise MachineError.of(problems, where)

    @classmethod
    def from_physical(
        cls,
        *,
        m1_kg: float,
        chassis_kg: float,
        traction_kg: float,
        chassis_j_kgm2: float,
        k2_n_per_m: float,
        k3_n_per_m: float,
        a_m: float,
        b_m: float,
        m0r_kgm: float,
        c2_ns_per_m: float = 0.0,
        c3_ns_per_m: float = 0.0,
        machine_id: str = "",
    ) -> Machine:
        """Build from physical inputs: chassis ``m``, traction group ``m'``, ``J``.

        ``m2 = m + m'``, ``m3 = J + m' b^2``, ``m23 = m' b`` (paper eq. 6-7).
        """
        for key, v in (("chassis_kg", chassis_kg), ("traction_kg", traction_kg),
                       ("chassis_j_kgm2", chassis_j_kgm2), ("b_m", b_m)):
            if _number(key, v, machine_id) <= 0:
                raise MachineError(key, v, "must be > 0", machine_id)
        return cls(
            m1_kg=m1_kg,
            m2_kg=chassis_kg + traction_kg,
            m3_kgm2=chassis_j_kgm2 + traction_kg * b_m * b_m,
            m23_kgm=traction_kg * b_m,
            k2_n_per_m=k2_n_per_m,
            k3_n_per_m=k3_n_per_m,
            a_m=a_m,
            b_m=b_m,
            m0r_kgm=m0r_kgm,
            c2_ns_per_m=c2_ns_per_m,
            c3_ns_per_m=c3_ns_per_m,
            machine_id=machine_id,
        )

    @classmethod
    def paper(cls) -> Machine:
        """The case-study machine of Bratu, with the errata corrected.

        ``m~23 = 10^3`` kg m (the printed ``10^6`` makes ``M`` indefinite) and
        ``k3 = 1.25e6`` N/m (printed as a second ``k1``).
        """
        return cls(
            m1_kg=2.0e3, m2_kg=4.5e3, m3_kgm2=32.0e3, m23_kgm=1.0e3,
            k2_n_per_m=1.0e6, k3_n_per_m=1.25e6, a_m=1.0, b_m=2.0, m0r_kgm=2.0,
            machine_id="bratu-case-study",
        )

    # -- derived ----------------------------------------------------------------
    def to_mapping(self) -> dict[str, str]:
        """Contract keys to decimal strings (``repr`` round-trips floats exactly);
        the list keys comma-separated, as in a ``roller`` record."""
        out = {"machine_id": self.machine_id}
        for key in CONTRACT_KEYS:
            out[key] = repr(float(getattr(self, key)))
        for key, absent in V2_KEYS.items():
            v = float(getattr(self, key))
            if not (v == absent or (math.isnan(v) and math.isnan(absent))):
                out[key] = repr(v)
        for key in LIST_KEYS:
            if getattr(self, key):
                out[key] = list_text(getattr(self, key))
        for key, v in self.tolerances:
            out[key] = repr(float(v))
        return out

    @property
    def traction_kg(self) -> float:
        """``m' = m~23 / b`` (kg): the traction group's mass."""
        return self.m23_kgm / self.b_m

    @property
    def static_drum_load_n(self) -> float:
        """Static vertical load of the drum on the soil (N).

        Drum weight plus the share of the chassis weight carried by the front
        mount: the chassis ``m = m~2 - m'`` sits at C, the traction group ``m'``
        at I3 directly over the tyres, so the mount carries ``m g b/(a+b)``.
        """
        chassis = self.m2_kg - self.traction_kg
        return G_MPS2 * (self.m1_kg + chassis * self.b_m / (self.a_m + self.b_m))


def _merged(first, more) -> list[tuple[str, object, str]]:
    """Problems of both lists, each once, in order."""
    out: list[tuple[str, object, str]] = []
    for p in (*first, *more):
        if not any(p[0] == q[0] and p[2] == q[2] for q in out):
            out.append(p)
    return out

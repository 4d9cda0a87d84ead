"""The machine's list-valued keys (contract v3): the amplitude settings.

``m0r_settings_kgm`` lists the eccentric moments of the machine's amplitude
settings (kg m) and ``phase_ref_rad_settings`` the phase pulse's reference
angle at each (rad), in the same order. A machine file gives them as TOML
lists, a ``roller`` record as comma-separated decimal strings
(``"2.0,1.0"``); a list or tuple of numbers or decimal strings is accepted
too. Their uncertainties are those of the single keys: the relative
``m0r_kgm_tol`` applies to every moment and the absolute ``phase_ref_rad_tol``
to every angle (there is no ``m0r_settings_kgm_tol``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from .machine_checks import PLAUSIBLE, MachineError, _number

MOMENTS_KEY = "m0r_settings_kgm"
ANGLES_KEY = "phase_ref_rad_settings"
#: Each list key and the single key whose plausible range its entries share.
ENTRY_RANGE_OF = {MOMENTS_KEY: "m0r_kgm", ANGLES_KEY: "phase_ref_rad"}

Problems = list[tuple[str, object, str]]


def parse_list(key: str, value: object, problems: Problems) -> tuple[float, ...] | None:
    """``value`` as a tuple of floats, NaN in place of each entry that is not a
    finite number; None when ``value`` is no list at all. Every problem is
    added to ``problems``, naming the entry.

    Parameters
    ----------
    key : str
        The list key, for the messages.
    value : str, list, tuple or number
        ``"2.0,1.0"`` (a ``roller`` record), a list of numbers or decimal
        strings (a TOML list), or one number (a list of one).
    problems : list
        ``(key, entry, reason)`` appended per bad entry.

    Examples
    --------
    >>> parse_list("m0r_settings_kgm", "2.0, 1.0", [])
    (2.0, 1.0)
    """
    if isinstance(value, bool) or not isinstance(value, str | int | float | Sequence):
        problems.append((key, value, "expected a list of numbers or a comma-separated "
                         f"decimal string, got {type(value).__name__}"))
        return None
    if isinstance(value, str):
        entries: Sequence[object] = [] if not value.strip() else value.split(",")
    elif isinstance(value, int | float):
        entries = [value]
    else:
        entries = value
    out: list[float] = []
    for i, entry in enumerate(entries, start=1):
        where = f"entry {i} of {len(entries)}"
        if isinstance(entry, str) and not entry.strip():
            problems.append((key, value, f"{where} is empty"))
            out.append(math.nan)
            continue
        try:
            out.append(_number(key, entry, ""))
        except MachineError as err:
            problems.append((key, entry, f"{where}: {err.reason}"))
            out.append(math.nan)
    return tuple(out)


def collect_lists(values: Mapping[str, object], problems: Problems) -> dict[str, tuple]:
    """The list keys given in ``values`` (absent, None or ``""``: not given),
    parsed (NaN for a bad entry, named in ``problems``) and checked by
    :func:`list_problems`."""
    out = {}
    for key in ENTRY_RANGE_OF:
        if key in values and values[key] is not None and values[key] != "":
            parsed = parse_list(key, values[key], problems)
            if parsed is not None:
                out[key] = parsed
    problems += list_problems(out.get(MOMENTS_KEY, ()), out.get(ANGLES_KEY, ()))
    return out


def list_problems(moments: Sequence[float], angles: Sequence[float]) -> Problems:
    """What makes the settings impossible: a moment not > 0, angles without
    moments or of another count. (An entry that is not a finite number is
    named by :func:`parse_list`; NaN here stands for it.)"""
    out: Problems = []
    for i, v in enumerate(moments, start=1):
        if v <= 0:
            out.append((MOMENTS_KEY, v, f"entry {i} of {len(moments)} must be > 0"))
    if angles and not moments:
        out.append((ANGLES_KEY, tuple(angles), f"given without {MOMENTS_KEY} (one angle per "
                    "amplitude setting)"))
    elif angles and len(angles) != len(moments):
        out.append((ANGLES_KEY, tuple(angles), f"{len(angles)} angle(s) for "
                    f"{len(moments)} amplitude setting(s) in {MOMENTS_KEY}: one per setting"))
    return out


def list_plausibility(lists: Mapping[str, Sequence[float]]) -> Problems:
    """Entries outside the plausible range of their single key
    (:data:`~pipeline.model.machine_checks.PLAUSIBLE`)."""
    out: Problems = []
    for key, entries in lists.items():
        lo, hi = PLAUSIBLE[ENTRY_RANGE_OF[key]]
        for i, v in enumerate(entries, start=1):
            # a moment not > 0 is named by list_problems already
            if math.isfinite(v) and not (key == MOMENTS_KEY and v <= 0) and not lo <= v <= hi:
                out.append((key, v, f"entry {i} of {len(entries)} outside the plausible "
                            f"range for a roller, {lo:g} to {hi:g}"))
    return out


def list_text(entries: Sequence[float]) -> str:
    """Comma-separated decimal strings of a ``roller`` record (``repr`` round-trips).

    Examples
    --------
    >>> list_text((2.0, 1.0))
    '2.0,1.0'
    """
    return ",".join(repr(float(v)) for v in entries)

"""Read a CSV of spot tests (``--spot-tests FILE``): LWD or plate moduli at points.

Columns (header row, comma separated): ``latitude_deg``, ``longitude_deg``
(WGS84), ``test_type`` (free text such as ``LWD`` or ``plate``) and
``modulus_mpa`` (the test's modulus, MPa). Other columns are ignored. A row
whose position or modulus is not a number is left out with a warning naming
the file and the row.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..maps.spots import SpotTests
from .atomic import atomic_write_text

COLUMNS = ("latitude_deg", "longitude_deg", "test_type", "modulus_mpa")


def read_spot_tests(path: str | os.PathLike) -> tuple[SpotTests, list[str]]:
    """The spot tests and the warnings about left-out rows.

    Raises
    ------
    InputError
        The file cannot be read or lacks one of :data:`COLUMNS`.
    """
    p = Path(path)
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.DictReader(fh))
            header = rows[0].keys() if rows else []
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(p.name, f"spot tests: cannot read: {err}") from None
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise InputError(p.name, f"spot tests: no column {', '.join(missing)} (expected "
                         f"{', '.join(COLUMNS)})")
    lat, lon, kind, mod, notes = [], [], [], [], []
    for i, r in enumerate(rows, start=2):
        try:
            vals = [float(r[c]) for c in ("latitude_deg", "longitude_deg", "modulus_mpa")]
        except (TypeError, ValueError):
            notes.append(f"{p.name}: spot tests: row {i} left out (position or modulus not "
                         "a number)")
            continue
        if not all(np.isfinite(vals)) or not (-90 <= vals[0] <= 90 and -180 <= vals[1] <= 180):
            notes.append(f"{p.name}: spot tests: row {i} left out (position or modulus out "
                         "of range)")
            continue
        lat.append(vals[0])
        lon.append(vals[1])
        mod.append(vals[2] * 1e6)
        kind.append((r["test_type"] or "").strip() or "unknown")
    return SpotTests(np.array(lat), np.array(lon), np.array(kind, dtype=object),
                     np.array(mod), p.name), notes


def write_spot_tests(path: str | os.PathLike, spots: SpotTests) -> None:
    """Write spot tests in the same format, atomically."""
    lines = [",".join(COLUMNS)]
    for a, b, t, m in zip(spots.latitude_deg, spots.longitude_deg, spots.test_type,
                          spots.modulus_pa, strict=True):
        lines.append(f"{float(a)!r},{float(b)!r},{t},{float(m) / 1e6!r}")
    atomic_write_text(path, "\n".join(lines) + "\n")

"""The map of one log as plain columns: its cells, and its cells per pass.

These are what an input's resume record keeps (lists of plain values, NaN as
None) and what :mod:`.map_files` writes: ``cells.parquet`` / ``cells.geojson``
(one row per cell) and ``cells_ic.csv`` (one row per cell and pass, in the
intelligent-compaction data style). Column meanings: :mod:`.columns`.
"""

from __future__ import annotations

import math

import lazy_loader as lazy
import numpy as np

from ..recording import iso_time

# pyproj loads with the first map: a log without position does without it
projection = lazy.load("pipeline.maps.projection", suppress_warning=True)

#: GGA-style GNSS quality of a cell pass: 4 (RTK fixed) when the fixes there had
#: a horizontal 1-sigma at or below this (m), 5 (float) above, 0 unknown.
FIXED_STD_M = 0.10

CELL_COLUMNS = (
    "source", "cell_id", "easting_m", "northing_m", "latitude_deg", "longitude_deg",
    "pass_count", "k1_last_n_per_m", "k1_last_low_n_per_m", "k1_last_high_n_per_m",
    "k1_last_pass", "k1_last_source", "cmv_last", "omega_last_rad_s", "a1_last_mm",
    "mode_last", "time_last_utc", "k1_per_pass_n_per_m",
)
IC_COLUMNS = (
    "source", "cell_id", "easting_m", "northing_m", "pass", "time_utc", "k1_n_per_m",
    "k1_low_n_per_m", "k1_high_n_per_m", "cmv", "frequency_hz", "amplitude_mm", "mode",
    "gnss_quality", "gnss_std_m", "analysis_pass",
)


def _plain(v: np.ndarray) -> list:
    """Plain Python values; non-finite floats as None."""
    out = v.tolist()
    if v.dtype.kind == "f":
        return [x if math.isfinite(x) else None for x in out]
    return out


def gnss_quality(std_m: np.ndarray) -> np.ndarray:
    """4 (RTK fixed), 5 (float) or 0 (unknown) from the horizontal 1-sigma (m)."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(std_m), np.where(std_m <= FIXED_STD_M, 4, 5), 0)


def _times(t0_ns: int, t_s: np.ndarray) -> list[str]:
    return [iso_time(t0_ns, float(t)) for t in t_s]


def cell_columns(lot_map, source: str, t0_ns: int) -> dict[str, list]:
    """One entry per mapped cell (:data:`CELL_COLUMNS`)."""
    m = lot_map
    cp = m.passes
    lat, lon = projection.to_wgs84(m.grid.epsg, m.easting_m, m.northing_m)
    # k1 of every coverage of each cell, in order
    bounds = np.r_[0, m.last + 1]
    per_pass = [_plain(cp.k1_n_per_m[a:b]) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    coverage = np.where(m.last_k1 >= 0, cp.coverage[np.maximum(m.last_k1, 0)], 0)
    return {
        "source": [source] * m.cell.size,
        "cell_id": _plain(m.cell),
        "easting_m": _plain(m.easting_m), "northing_m": _plain(m.northing_m),
        "latitude_deg": _plain(lat), "longitude_deg": _plain(lon),
        "pass_count": _plain(m.pass_count),
        "k1_last_n_per_m": _plain(m.last_value("k1_n_per_m")),
        "k1_last_low_n_per_m": _plain(m.last_value("k1_low_n_per_m")),
        "k1_last_high_n_per_m": _plain(m.last_value("k1_high_n_per_m")),
        "k1_last_pass": _plain(coverage),
        "k1_last_source": [str(x) for x in m.last_value("k1_source")],
        "cmv_last": _plain(cp.cmv[m.last]),
        "omega_last_rad_s": _plain(cp.omega_rad_s[m.last]),
        "a1_last_mm": _plain(cp.a1_mm[m.last]),
        "mode_last": [str(x) for x in cp.mode[m.last]],
        "time_last_utc": _times(t0_ns, cp.t_s[m.last]),
        "k1_per_pass_n_per_m": per_pass,
    }


def ic_columns(lot_map, source: str, t0_ns: int) -> dict[str, list]:
    """One entry per cell and pass (:data:`IC_COLUMNS`)."""
    m = lot_map
    cp = m.passes
    e, n = m.grid.centres(cp.cell)
    return {
        "source": [source] * cp.cell.size,
        "cell_id": _plain(cp.cell),
        "easting_m": _plain(e), "northing_m": _plain(n),
        "pass": _plain(cp.coverage),
        "time_utc": _times(t0_ns, cp.t_s),
        "k1_n_per_m": _plain(cp.k1_n_per_m),
        "k1_low_n_per_m": _plain(cp.k1_low_n_per_m),
        "k1_high_n_per_m": _plain(cp.k1_high_n_per_m),
        "cmv": _plain(cp.cmv),
        "frequency_hz": _plain(cp.omega_rad_s / (2 * np.pi)),
        "amplitude_mm": _plain(cp.a1_mm),
        "mode": [str(x) for x in cp.mode],
        "gnss_quality": _plain(gnss_quality(cp.std_m)),
        "gnss_std_m": _plain(cp.std_m),
        "analysis_pass": _plain(cp.pass_no),
    }


def map_record(lot_map, source: str, t0_ns: int) -> dict[str, object]:
    """What an input's resume record keeps of its map."""
    g = lot_map.grid
    return {"epsg": g.epsg, "cell_m": g.cell_m, "cells": cell_columns(lot_map, source, t0_ns),
            "ic": ic_columns(lot_map, source, t0_ns)}

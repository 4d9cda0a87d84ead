"""The map of one log as a table of cell passes, and the site's map columns.

:func:`cell_pass_table` is what an input leaves in the site's store
(:mod:`pipeline.site.store`): one row per cell and pass, the cell's id on the
site grid. The site's map (:mod:`pipeline.site.merge`) is rebuilt from every
input's rows: ``cells.parquet`` / ``cells.geojson`` (:data:`CELL_COLUMNS`, one
row per cell) and ``cells_ic.csv`` (:data:`IC_COLUMNS`, one row per cell and
pass, in the intelligent-compaction data style). Column meanings:
:mod:`.map.columns`.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

# the site's modulus loads with the first map (``site.modulus`` at the call): a
# log without position does without it
from ... import site
from ...recording import iso_time

#: GGA-style GNSS quality of a cell pass: 4 (RTK fixed) when the fixes there had
#: a horizontal 1-sigma at or below this (m), 5 (float) above, 0 unknown.
FIXED_STD_M = 0.10

CELL_COLUMNS = (
    "source", "machine_id", "cell_id", "easting_m", "northing_m", "latitude_deg",
    "longitude_deg", "lot", "pass_count", "machine_count", "k1_last_n_per_m",
    "k1_last_low_n_per_m", "k1_last_high_n_per_m", "k1_last_pass", "k1_last_source",
    "modulus_last_mn_per_m2", "modulus_last_low_mn_per_m2", "modulus_last_high_mn_per_m2",
    "poisson_ratio", "cmv_last", "omega_last_rad_s", "a1_last_mm", "mode_last",
    "time_last_utc", "k1_per_pass_n_per_m",
)
IC_COLUMNS = (
    "source", "machine_id", "cell_id", "easting_m", "northing_m", "pass", "time_utc",
    "k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m", "modulus_mn_per_m2",
    "modulus_low_mn_per_m2", "modulus_high_mn_per_m2", "cmv", "frequency_hz",
    "amplitude_mm", "mode", "gnss_quality", "gnss_std_m", "analysis_pass",
)


def gnss_quality(std_m: np.ndarray) -> np.ndarray:
    """4 (RTK fixed), 5 (float) or 0 (unknown) from the horizontal 1-sigma (m)."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(std_m), np.where(std_m <= FIXED_STD_M, 4, 5), 0)


def _f(v: np.ndarray) -> pa.Array:
    """Floats with NaN as null."""
    v = np.asarray(v, float)
    return pa.array(v, pa.float64(), mask=~np.isfinite(v))


def _plane_modulus(cp, machine: dict | None, c1_of: dict[int, float]):
    """The plane-strain modulus ``E / (1 - nu^2)`` (Pa) of each cell pass and its
    95 % interval (NaN without ``k1`` or the drum's geometry)."""
    nan = np.full(cp.cell.size, np.nan)
    geo = site.modulus.machine_geometry(machine)
    if geo is None:
        return nan, nan, nan
    width, radius, static = geo
    c1 = np.array([c1_of.get(int(p), np.nan) for p in cp.pass_no]) if cp.cell.size else nan
    force = site.modulus.contact_force_n(static, cp.k1_n_per_m, c1, cp.omega_rad_s, cp.a1_mm)
    return site.modulus.modulus_interval(cp.k1_n_per_m, cp.k1_low_n_per_m,
                                         cp.k1_high_n_per_m, force, width, radius, 0.0)


def cell_pass_table(lot_map, source: str, sha256: str, t0_ns: int, machine: dict | None,
                    c1_of: dict[int, float]) -> pa.Table:
    """One row per cell and pass of one input, for the site's store.

    Parameters
    ----------
    lot_map : LotMap
    source, sha256 : str
        The input's name and digest.
    t0_ns : int
        Epoch time of the recording's time zero (ns).
    machine : dict or None
        The machine's contract keys (``machine_id``, the drum's geometry, masses).
    c1_of : dict
        Soil damping (N s/m) of each analysis pass, by pass number.
    """
    m = lot_map
    cp = m.passes
    e, n = m.grid.centres(cp.cell)
    e_mid, e_low, e_high = _plane_modulus(cp, machine, c1_of)
    t_ns = np.asarray(t0_ns + np.round(cp.t_s * 1e9), dtype=np.int64)
    k = cp.cell.size
    mid = str((machine or {}).get("machine_id") or "")
    return pa.table({
        "cell_id": pa.array(m.grid.site_ids(cp.cell), pa.int64()),
        "easting_m": _f(e), "northing_m": _f(n),
        "epsg": pa.array(np.full(k, m.grid.epsg), pa.int32()),
        "t_ns": pa.array(t_ns, pa.int64()),
        "time_utc": pa.array([iso_time(t0_ns, float(t)) for t in cp.t_s], pa.string()),
        "input_pass": pa.array(cp.coverage, pa.int64()),
        "k1_n_per_m": _f(cp.k1_n_per_m), "k1_low_n_per_m": _f(cp.k1_low_n_per_m),
        "k1_high_n_per_m": _f(cp.k1_high_n_per_m),
        "k1_source": pa.array([str(x) for x in cp.k1_source], pa.string()),
        "plane_modulus_mn_per_m2": _f(e_mid / 1e6),
        "plane_modulus_low_mn_per_m2": _f(e_low / 1e6),
        "plane_modulus_high_mn_per_m2": _f(e_high / 1e6),
        "cmv": _f(cp.cmv), "omega_rad_s": _f(cp.omega_rad_s), "a1_mm": _f(cp.a1_mm),
        "mode": pa.array([str(x) for x in cp.mode], pa.string()),
        "gnss_quality": pa.array(gnss_quality(cp.std_m), pa.int64()),
        "gnss_std_m": _f(cp.std_m),
        "analysis_pass": pa.array(cp.pass_no, pa.int64()),
        "source": pa.array([source] * k, pa.string()),
        "sha256": pa.array([sha256] * k, pa.string()),
        "machine_id": pa.array([mid] * k, pa.string()),
    })

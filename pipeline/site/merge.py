"""The site's map from its store: every input's cell passes on one grid (duckdb).

The cell passes of every input (:mod:`.store`) are read in place. A cell has
one id on the site grid (:meth:`pipeline.maps.footprint.Grid.site_ids`); an
input mapped in another UTM zone than the site's has its cells' centres
reprojected into the site's zone and binned there. Per cell, the passes are
numbered in time over every input, day and machine (``pass``); the cell's
``pass_count`` counts them all, and its last values come from the latest pass
in time (``k1_last_*`` from the latest with a ``k1``). The modulus is the
store's plane-strain modulus times ``1 - nu^2``, ``nu`` that of the lot holding
the cell's centre (:data:`~.modulus.DEFAULT_POISSON` outside every lot).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.dataset as ds

from ..io.atomic import atomic_path
from ..maps.footprint import SITE_ROW
from ..maps.projection import to_projected, to_wgs84
from .modulus import DEFAULT_POISSON
from .store import glob

#: duckdb's memory limit for the rebuild (it spills to disk beyond it).
MEMORY_LIMIT = "1GB"


@dataclass
class SiteMap:
    """The site's cells, and the connection holding its ordered cell passes
    (table ``cpo``: the store's rows with ``pass``, ``lot``, ``nu``)."""

    epsg: int
    cell_m: float
    cells: dict  # column -> ndarray or list, one entry per cell, cell_id increasing
    con: duckdb.DuckDBPyConnection

    def close(self) -> None:
        self.con.close()


def connect() -> duckdb.DuckDBPyConnection:
    con = duckdb.connect()
    con.execute(f"SET memory_limit = '{MEMORY_LIMIT}'")
    # one thread: sums in one order, so a rebuild gives the same bytes every time
    con.execute("SET threads = 1")
    return con


def _foreign(out_dir, epsg: int, cell_m: float) -> pa.Table | None:
    """Cell passes of inputs mapped in another zone, re-binned on the site grid."""
    data = ds.dataset(glob(out_dir, "cell_passes").split("**")[0], format="parquet",
                      partitioning="hive")
    t = data.to_table(filter=ds.field("epsg") != epsg)
    if not t.num_rows:
        return None
    e_all = t.column("easting_m").to_numpy(zero_copy_only=False)
    n_all = t.column("northing_m").to_numpy(zero_copy_only=False)
    zone = t.column("epsg").to_numpy(zero_copy_only=False)
    e, n = np.empty_like(e_all), np.empty_like(n_all)
    for z in np.unique(zone):
        sel = zone == z
        lat, lon = to_wgs84(int(z), e_all[sel], n_all[sel])
        e[sel], n[sel] = to_projected(epsg, lat, lon)
    col, row = np.floor(e / cell_m), np.floor(n / cell_m)
    t = t.set_column(t.schema.get_field_index("cell_id"), "cell_id",
                     pa.array((row * SITE_ROW + col).astype(np.int64)))
    t = t.set_column(t.schema.get_field_index("easting_m"), "easting_m",
                     pa.array((col + 0.5) * cell_m))
    return t.set_column(t.schema.get_field_index("northing_m"), "northing_m",
                        pa.array((row + 0.5) * cell_m))


def _cell_passes(con, out_dir, epsg: int, cell_m: float) -> None:
    """View ``cp``: the store's cell passes, all on the site's zone."""
    src = glob(out_dir, "cell_passes")
    con.execute(f"CREATE VIEW cp0 AS SELECT * EXCLUDE (day, machine), day FROM read_parquet("
                f"'{_q(src)}', hive_partitioning = true, union_by_name = true)")
    zones = [r[0] for r in con.execute("SELECT DISTINCT epsg FROM cp0").fetchall()]
    if all(z == epsg for z in zones):
        con.execute("CREATE VIEW cp AS SELECT * FROM cp0")
        return
    foreign = _foreign(out_dir, epsg, cell_m)
    con.register("foreign_cp", foreign)
    con.execute(f"CREATE VIEW cp AS SELECT * FROM cp0 WHERE epsg = {int(epsg)} "
                "UNION ALL BY NAME SELECT * EXCLUDE (machine) FROM foreign_cp")


def _q(text: str) -> str:
    return text.replace("'", "''")


def distinct_cells(con) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The site's cells (id increasing) and their centres (m)."""
    t = con.execute("SELECT cell_id, any_value(easting_m), any_value(northing_m) FROM cp "
                    "GROUP BY cell_id ORDER BY cell_id").fetchnumpy()
    return (np.asarray(t["cell_id"], np.int64), *(np.asarray(v, float) for k, v in t.items()
                                                   if k != "cell_id"))


CELLS_SQL = """
SELECT cell_id, any_value(easting_m) AS easting_m, any_value(northing_m) AS northing_m,
  any_value(lot) AS lot, any_value(nu) AS poisson_ratio,
  count(*) AS pass_count, count(DISTINCT machine_id) AS machine_count,
  arg_max_null(source, pass) AS source, arg_max_null(machine_id, pass) AS machine_id,
  arg_max_null(k1_n_per_m, pass) FILTER (WHERE k1_n_per_m IS NOT NULL) AS k1_last_n_per_m,
  arg_max_null(k1_low_n_per_m, pass) FILTER (WHERE k1_n_per_m IS NOT NULL)
    AS k1_last_low_n_per_m,
  arg_max_null(k1_high_n_per_m, pass) FILTER (WHERE k1_n_per_m IS NOT NULL)
    AS k1_last_high_n_per_m,
  coalesce(max(pass) FILTER (WHERE k1_n_per_m IS NOT NULL), 0) AS k1_last_pass,
  coalesce(arg_max_null(k1_source, pass) FILTER (WHERE k1_n_per_m IS NOT NULL), '')
    AS k1_last_source,
  arg_max_null(modulus_mn_per_m2, pass) FILTER (WHERE k1_n_per_m IS NOT NULL)
    AS modulus_last_mn_per_m2,
  arg_max_null(modulus_low_mn_per_m2, pass) FILTER (WHERE k1_n_per_m IS NOT NULL)
    AS modulus_last_low_mn_per_m2,
  arg_max_null(modulus_high_mn_per_m2, pass) FILTER (WHERE k1_n_per_m IS NOT NULL)
    AS modulus_last_high_mn_per_m2,
  arg_max_null(cmv, pass) AS cmv_last, arg_max_null(omega_rad_s, pass) AS omega_last_rad_s,
  arg_max_null(a1_mm, pass) AS a1_last_mm, arg_max_null(mode, pass) AS mode_last,
  arg_max_null(time_utc, pass) AS time_last_utc,
  list(k1_n_per_m ORDER BY pass) AS k1_per_pass_n_per_m
FROM cpo GROUP BY cell_id ORDER BY cell_id
"""


def _ordered(con, cell_lot: pa.Table | None) -> None:
    """Table ``cpo``: each cell pass with its site-wide ``pass`` number, lot and
    Poisson ratio, and the modulus at that ratio."""
    if cell_lot is None:
        cell_lot = pa.table({"cell_id": pa.array([], pa.int64()),
                             "lot": pa.array([], pa.string()),
                             "nu": pa.array([], pa.float64())})
    con.register("cell_lot", cell_lot)
    con.execute(f"""
        CREATE TEMP TABLE cpo AS
        WITH j AS (SELECT cp.*, coalesce(l.lot, '') AS lot,
                          coalesce(l.nu, {DEFAULT_POISSON}) AS nu
                   FROM cp LEFT JOIN cell_lot l USING (cell_id))
        SELECT *,
          row_number() OVER (PARTITION BY cell_id ORDER BY t_ns, sha256, input_pass) AS pass,
          plane_modulus_mn_per_m2 * (1 - nu * nu) AS modulus_mn_per_m2,
          plane_modulus_low_mn_per_m2 * (1 - nu * nu) AS modulus_low_mn_per_m2,
          plane_modulus_high_mn_per_m2 * (1 - nu * nu) AS modulus_high_mn_per_m2
        FROM j""")


def site_map(out_dir: str | os.PathLike, epsg: int, cell_m: float,
             assign_lots=None) -> SiteMap:
    """The site's cells from the store.

    Parameters
    ----------
    out_dir : path
    epsg : int
        The site's UTM zone.
    cell_m : float
        Cell size (m).
    assign_lots : callable, optional
        ``(cell_id, easting_m, northing_m) -> pa.Table`` of ``cell_id``, ``lot``,
        ``nu`` for the cells inside a lot (:func:`.lots.assign`).
    """
    con = connect()
    _cell_passes(con, out_dir, epsg, cell_m)
    cell_lot = None
    if assign_lots is not None:
        cell_lot = assign_lots(*distinct_cells(con))
    _ordered(con, cell_lot)
    t = con.sql(CELLS_SQL).to_arrow_table()
    cells = {name: t.column(name).to_pylist() for name in t.column_names}
    lat, lon = to_wgs84(epsg, np.asarray(cells["easting_m"], float),
                        np.asarray(cells["northing_m"], float))
    cells["latitude_deg"], cells["longitude_deg"] = lat.tolist(), lon.tolist()
    return SiteMap(int(epsg), float(cell_m), cells, con)


IC_SQL = """
SELECT source, machine_id, cell_id, easting_m, northing_m, pass, time_utc, k1_n_per_m,
  k1_low_n_per_m, k1_high_n_per_m, modulus_mn_per_m2, modulus_low_mn_per_m2,
  modulus_high_mn_per_m2, cmv, omega_rad_s / (2 * pi()) AS frequency_hz,
  a1_mm AS amplitude_mm, mode, gnss_quality, gnss_std_m, analysis_pass
FROM cpo ORDER BY cell_id, pass
"""


def write_ic_csv(site: SiteMap, path: str | os.PathLike) -> None:
    """``cells_ic.csv``: one row per cell and pass over the site, atomically."""
    with atomic_path(path) as tmp:
        site.con.execute(f"COPY ({IC_SQL}) TO '{_q(os.fspath(tmp))}' "
                         "(FORMAT csv, HEADER true)")


def pass_poisson(site: SiteMap) -> dict[tuple[str, int], tuple[float, str]]:
    """Per analysis pass (sha256, pass): the Poisson ratio and lot of the lot
    holding most of its cell passes (inputs in lots only)."""
    rows = site.con.execute(
        "SELECT sha256, analysis_pass, mode(nu), mode(lot) FROM cpo WHERE lot <> '' "
        "AND analysis_pass > 0 GROUP BY ALL").fetchall()
    return {(s, int(p)): (float(nu), str(lot)) for s, p, nu, lot in rows}


CURVE_SQL = """
SELECT a.{group} AS grp, a.pass AS coverage, count(*) AS cells,
  avg(a.k1_n_per_m) AS k1_mean, stddev_samp(a.k1_n_per_m) AS k1_sd,
  avg(a.modulus_mn_per_m2) AS modulus_mean,
  100 * (avg(a.k1_n_per_m) FILTER (WHERE b.k1_n_per_m IS NOT NULL)
         / avg(b.k1_n_per_m) - 1) AS gain_pct
FROM cpo a LEFT JOIN cpo b ON a.cell_id = b.cell_id AND b.pass = a.pass - 1
WHERE a.k1_n_per_m IS NOT NULL
GROUP BY ALL ORDER BY grp, coverage
"""


def compaction_curves(site: SiteMap, group: str = "lot") -> dict[str, list[dict]]:
    """Per lot (``group = 'lot'``; ``''`` outside every lot), the compaction curve:
    per site pass number n, the cells with a ``k1`` at their n-th pass, the mean
    and SD of ``k1`` (N/m), the mean modulus (MN/m²), and the gain over pass
    n-1 (%) on the cells that have both."""
    sql = CURVE_SQL.format(group=group) if group else CURVE_SQL.replace(
        "a.{group} AS grp", "'' AS grp")
    out: dict[str, list[dict]] = {}
    for grp, cov, cells, mean, sd, mod, gain in site.con.execute(sql).fetchall():
        out.setdefault(str(grp), []).append(
            {"coverage": int(cov), "cells": int(cells), "k1_mean_n_per_m": mean,
             "k1_sd_n_per_m": sd, "modulus_mean_mn_per_m2": mod, "gain_pct": gain})
    return out

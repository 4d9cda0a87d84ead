"""The map files' columns (``cells.*``, ``cells_ic.csv``): units and descriptions,
for ``docs/outputs.md``. Names as in :mod:`.map_tables`."""

from __future__ import annotations

from .column_doc import Column

CELL_DOCS: tuple[Column, ...] = (
    Column("source", "", "input file name", "str"),
    Column("cell_id", "", "cell index in the input's grid: column + row * columns, the "
           "grid aligned to multiples of the cell size in the UTM zone", "int64"),
    Column("easting_m", "m", "UTM easting of the cell's centre (the zone in the file's CRS)"),
    Column("northing_m", "m", "UTM northing of the cell's centre"),
    Column("latitude_deg", "deg", "WGS84 latitude of the cell's centre"),
    Column("longitude_deg", "deg", "WGS84 longitude of the cell's centre"),
    Column("pass_count", "", "times the drum's footprint covered the cell (every drive, "
           "vibrating or not)", "int64"),
    Column("k1_last_n_per_m", "N/m", "k1 measured in the cell's last pass with a k1: the "
           "drum's value as it passed the cell (a cell narrower than the drum carries the "
           "drum's value); empty without"),
    Column("k1_last_low_n_per_m", "N/m", "lower end of its 95 % interval"),
    Column("k1_last_high_n_per_m", "N/m", "upper end of its 95 % interval"),
    Column("k1_last_pass", "", "the cell's pass (coverage number) that k1 comes from; 0 "
           "without", "int64"),
    Column("k1_last_source", "", "track (the pass's stiffness track at that instant), pass "
           "(the pass's single k1, where it has no track) or empty", "str"),
    Column("cmv_last", "", "CMV of the cell's last pass"),
    Column("omega_last_rad_s", "rad/s", "excitation frequency in the cell's last pass"),
    Column("a1_last_mm", "mm", "drum displacement amplitude of the cell's last pass"),
    Column("mode_last", "", "vibratory (inside a pass window) or static", "str"),
    Column("time_last_utc", "", "when the drum centre passed the cell the last time (ISO "
           "8601 UTC)", "str"),
    Column("k1_per_pass_n_per_m", "N/m", "k1 of every pass over the cell, in order (a list; "
           "null where the pass has none)", "list[float64]"),
    Column("geometry", "", "the cell's square, WKB in the UTM CRS (GeoParquet) or a WGS84 "
           "polygon (GeoJSON)", "bytes"),
)

IC_DOCS: tuple[Column, ...] = (
    Column("source", "", "input file name", "str"),
    Column("cell_id", "", "as in cells.parquet", "int64"),
    Column("easting_m", "m", "UTM easting of the cell's centre"),
    Column("northing_m", "m", "UTM northing of the cell's centre"),
    Column("pass", "", "the cell's pass number (1 = the first time the drum covered it)",
           "int64"),
    Column("time_utc", "", "when the drum centre passed the cell (ISO 8601 UTC)", "str"),
    Column("k1_n_per_m", "N/m", "k1 the drum measured there; empty without"),
    Column("k1_low_n_per_m", "N/m", "lower end of its 95 % interval"),
    Column("k1_high_n_per_m", "N/m", "upper end of its 95 % interval"),
    Column("cmv", "", "CMV of the pass"),
    Column("frequency_hz", "Hz", "excitation frequency"),
    Column("amplitude_mm", "mm", "drum displacement amplitude of the pass"),
    Column("mode", "", "vibratory or static", "str"),
    Column("gnss_quality", "", "GGA-style code of the fixes there: 4 RTK fixed (horizontal "
           "1-sigma <= 0.10 m), 5 float, 0 unknown", "int64"),
    Column("gnss_std_m", "m", "horizontal 1-sigma of the fixes there"),
    Column("analysis_pass", "", "the row of passes.csv whose window holds the instant; 0 "
           "none", "int64"),
)


def _table(cols: tuple[Column, ...]) -> list[str]:
    return ["| column | unit | type | description |", "|---|---|---|---|",
            *(f"| `{c.name}` | {c.unit or '-'} | `{c.pandas}` | {c.description} |"
              for c in cols)]


def map_markdown() -> list[str]:
    """The map files' part of ``docs/outputs.md``."""
    return [
        "", "# The map of a lot (logs with GNSS position)", "",
        "For every input with position (`/gnss/fix`, or the CSV's `latitude_deg`, "
        "`longitude_deg`, `gnss_quality`), `analyze` maps the drum's footprint onto square "
        "cells (`--cell`, default 0.5 m) in the UTM zone of the fixes; the method is in "
        "`docs/map_method.md`. A run without any input with position writes none of these "
        "files.", "",
        "- `cells.parquet`: GeoParquet 1.1, one row per cell, `geometry` WKB in the UTM CRS "
        "(PROJJSON in the file's `geo` metadata).",
        "- `cells.geojson`: the same cells, RFC 7946 (WGS84 longitude, latitude; 8 decimals).",
        "- `cells_ic.csv`: one row per cell and pass, in the intelligent-compaction data "
        "style.",
        "- `summary.json`, per input `map`: `cells`, `area_m2`, `k1_mean_n_per_m`, "
        "`k1_sd_n_per_m`, `k1_cv_pct` (over the cells' last k1), `cells_with_k1_pct`, "
        "`area_pct_by_min_passes` (share of the mapped area with at least n passes), "
        "`area_at_target_passes_pct` (`--target-passes`), `area_at_target_k1_pct` "
        "(`--target-k1`, share of the cells with a k1), `compaction_curve` (per pass "
        "number n: cells, mean and SD of k1 at their n-th pass, gain over pass n-1 on the "
        "same cells), `crs`; with `--spot-tests FILE`, `spot_tests`: per test its cell's "
        "k1, and the regression of the modulus on k1 (`all`, `by_type`: `n`, "
        "`slope_pa_per_n_per_m`, `intercept_pa`, `r2`, `residual_sd_pa`).",
        "", "## cells.parquet and cells.geojson", "", *_table(CELL_DOCS),
        "", "## cells_ic.csv", "", *_table(IC_DOCS),
    ]

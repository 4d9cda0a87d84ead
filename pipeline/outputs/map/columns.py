"""The map files' columns (``cells.*``, ``cells_ic.csv``): units and descriptions,
for ``docs/outputs.md``. Names as in :mod:`.map.tables`."""

from __future__ import annotations

from ..tables.column_doc import Column

_MODULUS = ("soil modulus E from the cell's k1 and the drum's line contact (Lundberg's "
            "formula, k1 the tangent stiffness at the static load plus the pass's dynamic "
            "contact force; E = (1 - nu^2) E*, nu the lot's Poisson ratio, default 0.3; "
            "docs/map_method.md); empty without k1 or without drum_width_m and drum_radius_m")

CELL_DOCS: tuple[Column, ...] = (
    Column("source", "", "input file of the cell's latest pass", "str"),
    Column("machine_id", "", "machine of the cell's latest pass", "str"),
    Column("cell_id", "", "cell id on the site grid: row * 10^8 + column, column = "
           "floor(easting / cell), row = floor(northing / cell) in the site's UTM zone (that "
           "of the site's first fix); the same in every input and run", "int64"),
    Column("easting_m", "m", "UTM easting of the cell's centre (the zone in the file's CRS)"),
    Column("northing_m", "m", "UTM northing of the cell's centre"),
    Column("latitude_deg", "deg", "WGS84 latitude of the cell's centre"),
    Column("longitude_deg", "deg", "WGS84 longitude of the cell's centre"),
    Column("lot", "", "the lot (--lot FILE) holding the cell's centre; empty outside every "
           "lot", "str"),
    Column("pass_count", "", "times a drum's footprint covered the cell with the vibrator "
           "running, over every input, day and machine of the site (a drive with the "
           "vibration off, as in a lane change, is no pass)", "int64"),
    Column("machine_count", "", "machines that rolled the cell", "int64"),
    Column("k1_last_n_per_m", "N/m", "k1 measured in the cell's latest pass in time with a "
           "k1: the drum's value as it passed the cell (a cell narrower than the drum carries "
           "the drum's value); empty without"),
    Column("k1_last_low_n_per_m", "N/m", "lower end of its 95 % interval"),
    Column("k1_last_high_n_per_m", "N/m", "upper end of its 95 % interval"),
    Column("k1_last_pass", "", "the cell's pass (site-wide number, in time) that k1 comes "
           "from; 0 without", "int64"),
    Column("k1_last_source", "", "track (the pass's stiffness track at that instant), pass "
           "(the pass's single k1, where it has no track) or empty", "str"),
    Column("modulus_last_mn_per_m2", "MN/m²", _MODULUS + ", at the pass of k1_last"),
    Column("modulus_last_low_mn_per_m2", "MN/m²", "lower end of its 95 % interval (the k1 "
           "interval, the secant/tangent reading and the formula's tolerance)"),
    Column("modulus_last_high_mn_per_m2", "MN/m²", "upper end of its 95 % interval"),
    Column("poisson_ratio", "", "the soil's Poisson ratio used for the modulus (the lot's, "
           "default 0.3)"),
    Column("cmv_last", "", "CMV of the cell's latest pass"),
    Column("omega_last_rad_s", "rad/s", "excitation frequency in the cell's latest pass"),
    Column("a1_last_mm", "mm", "drum displacement amplitude of the cell's latest pass"),
    Column("mode_last", "", "vibratory: the vibrator ran (static drives are no passes)",
           "str"),
    Column("time_last_utc", "", "when the drum centre passed the cell the last time (ISO "
           "8601 UTC)", "str"),
    Column("k1_per_pass_n_per_m", "N/m", "k1 of every pass over the cell, in time order (a "
           "list; null where the pass has none)", "list[float64]"),
    Column("geometry", "", "the cell's square, WKB in the UTM CRS (GeoParquet) or a WGS84 "
           "polygon (GeoJSON)", "bytes"),
)

IC_DOCS: tuple[Column, ...] = (
    Column("source", "", "input file name", "str"),
    Column("machine_id", "", "the machine of the pass", "str"),
    Column("cell_id", "", "as in cells.parquet", "int64"),
    Column("easting_m", "m", "UTM easting of the cell's centre"),
    Column("northing_m", "m", "UTM northing of the cell's centre"),
    Column("pass", "", "the cell's pass number over the site, in time (1 = the first time "
           "any drum covered it)", "int64"),
    Column("time_utc", "", "when the drum centre passed the cell (ISO 8601 UTC)", "str"),
    Column("k1_n_per_m", "N/m", "k1 the drum measured there; empty without"),
    Column("k1_low_n_per_m", "N/m", "lower end of its 95 % interval"),
    Column("k1_high_n_per_m", "N/m", "upper end of its 95 % interval"),
    Column("modulus_mn_per_m2", "MN/m²", _MODULUS),
    Column("modulus_low_mn_per_m2", "MN/m²", "lower end of its 95 % interval"),
    Column("modulus_high_mn_per_m2", "MN/m²", "upper end of its 95 % interval"),
    Column("cmv", "", "CMV of the pass"),
    Column("frequency_hz", "Hz", "excitation frequency"),
    Column("amplitude_mm", "mm", "drum displacement amplitude of the pass"),
    Column("mode", "", "vibratory (static drives are no cell passes)", "str"),
    Column("gnss_quality", "", "GGA-style code of the fixes there: 4 RTK fixed (horizontal "
           "1-sigma <= 0.10 m), 5 float, 0 unknown", "int64"),
    Column("gnss_std_m", "m", "horizontal 1-sigma of the fixes there"),
    Column("analysis_pass", "", "the row of passes.csv (of that source) whose window holds "
           "the instant; 0 none", "int64"),
)


def _table(cols: tuple[Column, ...]) -> list[str]:
    return ["| column | unit | type | description |", "|---|---|---|---|",
            *(f"| `{c.name}` | {c.unit or '-'} | `{c.pandas}` | {c.description} |"
              for c in cols)]


def map_markdown() -> list[str]:
    """The map files' part of ``docs/outputs.md``."""
    return [
        "", "# The map of the site (logs with GNSS position)", "",
        "For every input with position (`/gnss/fix`, or the CSV's `latitude_deg`, "
        "`longitude_deg`, `gnss_quality`), `analyze` maps the drum's footprint onto square "
        "cells (`--cell`, default 0.5 m) of one site grid in the UTM zone of the site's "
        "first fix; the method is in `docs/map_method.md`, the site over days in "
        "`docs/site.md`. The map covers every input of the site: the run's, and with "
        "`--resume` every earlier run's into the same folder. A site without any input "
        "with position writes none of these files.", "",
        "- `cells.parquet`: GeoParquet 1.1, one row per cell, `geometry` WKB in the UTM CRS "
        "(PROJJSON in the file's `geo` metadata).",
        "- `cells.geojson`: the same cells, RFC 7946 (WGS84 longitude, latitude; 8 decimals).",
        "- `cells_ic.csv`: one row per cell and pass over the site (the cell-pass history, "
        "as IC servers keep it), in cell then time order.",
        "- `roll_again.geojson` (with `--lot FILE`): the areas to roll again, one "
        "(Multi)Polygon feature each (the union of its cells, WGS84), with its `lot`, "
        "`cells`, `area_m2`, centre and what it `lacks` (as in `summary.json`).",
        "- `site/`: the site's store, a Parquet dataset partitioned by `day` (UTC date of "
        "the input's start) and `machine`: `passes/` (the rows of passes.csv with `sha256`) "
        "and `cell_passes/` (each input's cell passes, its plane-strain modulus "
        "`plane_modulus_*_mn_per_m2` = E / (1 - nu^2)); `site.json` lists its inputs "
        "(each recording's files, path and sha256, and its header: machine, first and last "
        "log time).",
        "- `summary.json`, per input `map`: that input's own statistics (`cells`, "
        "`area_m2`, `k1_mean_n_per_m`, `k1_sd_n_per_m`, `k1_cv_pct`, `cells_with_k1_pct`, "
        "`area_pct_by_min_passes`, `area_at_target_passes_pct`, `area_at_target_k1_pct`, "
        "`compaction_curve`, `crs`; with `--spot-tests FILE`, `spot_tests`).",
        "- `summary.json` `site`: `grid` (`epsg`, `cell_m`), `run` (inputs `analysed`, "
        "`resumed`, `analysed_again` with the reason, `continued`: new files joined to the "
        "stored recording they continue, `not_continued` with the reason, `left_out` "
        "duplicates), `map` (over "
        "every mapped cell: `cells`, `area_m2`, `machines`, `k1` and `modulus` mean, SD, "
        "CV, `area_pct_by_min_passes`, targets, `compaction_curve` by site pass number) and "
        "`lots` (with `--lot FILE`, per lot over its area, unrolled cells included: "
        "`rolled_area_pct`, `area_pct_by_min_passes`, `area_at_target_*_pct`, "
        "`area_at_every_target_pct`, `k1` and `modulus` spread, `compaction_curve`, "
        "`roll_again`: connected areas missing a target, each with `cells`, `area_m2`, "
        "its centre and what it `lacks`).",
        "", "## cells.parquet and cells.geojson", "", *_table(CELL_DOCS),
        "", "## cells_ic.csv", "", *_table(IC_DOCS),
    ]

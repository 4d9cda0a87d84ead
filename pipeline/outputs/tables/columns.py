"""Every column of ``passes.csv`` / ``passes.parquet``: its unit and description.

The one table behind the Parquet field metadata (``unit``, ``description``)
and ``docs/outputs.md`` (``python -m pipeline.outputs.tables.columns --write
docs/outputs.md``, or ``make docs``). Adding a column is one line in
``COLUMNS``; a column a row carries that is not here is still written, with
an empty description, and ``tests/outputs/tables/test_columns.py`` lists it.
"""

from __future__ import annotations

import argparse
import sys

from ..files import atomic_write_text
from ..map.columns import map_markdown  # the map files' tables
from .column_doc import Column

COLUMNS: tuple[Column, ...] = (
    # -- the contract's columns, in the contract's order ---------------------------
    Column("source", "", "input file name (of a recording across rotated files, its first "
           "file)", "str"),
    Column("pass", "", "1-based pass index within the recording (a file, or rotated files "
           "joined), in time order", "int64"),
    Column("t_start_s", "s", "start of the pass window, from the recording's first sample"),
    Column("t_end_s", "s", "end of the pass window, from the recording's first sample"),
    Column("status", "", "ok, not_identifiable, loss_of_contact, model_misfit, bad_data or "
           "incomplete", "str"),
    Column("k1_n_per_m", "N/m", "fitted soil stiffness; empty unless the data determine it"),
    Column("k1_low_n_per_m", "N/m", "lower end of the 95 % interval of k1"),
    Column("k1_high_n_per_m", "N/m", "upper end of the 95 % interval of k1"),
    Column("c1_ns_per_m", "N s/m", "soil damping as a viscous dashpot (the law k1 is "
           "defined under); a frequency-independent loss factor at the operating speed is "
           "eta = omega_op c1 / k1, and at the drum-soil resonance omega_n3 c1 / k1"),
    Column("omega_n1_rad_s", "rad/s", "first undamped natural frequency of the model at k1"),
    Column("omega_n2_rad_s", "rad/s", "second undamped natural frequency of the model at k1"),
    Column("omega_n3_rad_s", "rad/s", "third undamped natural frequency (drum on soil) at k1"),
    Column("omega_op_rad_s", "rad/s", "median excitation frequency of the pass's steady part"),
    Column("a1_op_mm", "mm", "displacement amplitude of the drum x1 at omega_op"),
    Column("ax_op_mm", "mm", "displacement amplitude of the chassis heave x at omega_op"),
    Column("aphi_op_rad", "rad", "amplitude of the chassis pitch phi at omega_op"),
    Column("isolation_pct", "%", "100 * (1 - ax_op / a1_op)"),
    Column("message", "", "why the status is not ok, in words", "str"),
    # -- v2 columns every version keeps, and the pass's absolute time -------------
    Column("warnings", "", "what bears on the pass's k1 even when it is ok", "str"),
    Column("k1_evidence", "", "what k1 stands on: sweep, pulse or empty", "str"),
    # -- v3 columns every version keeps --------------------------------------------
    Column("m0r_kgm", "kg m", "the eccentric moment of the amplitude setting the pass ran at "
           "(before the change, for a pass whose setting changed inside it)"),
    Column("m0r_evidence", "", "where m0r_kgm comes from: logged (the log's amplitude "
           "topic or column), inferred (the declared setting the drum's amplitude scale "
           "says) or machine_file (the only moment declared); empty where it could not be "
           "inferred (no sweep)", "str"),
    Column("machine_id", "", "the machine of the pass (the log's machine_id)", "str"),
    Column("modulus_mn_per_m2", "MN/m²", "machine-independent soil modulus E of the pass "
           "from k1 and the drum's line contact on an elastic half-space (Lundberg's formula "
           "solved for the contact width; k1 taken as the tangent stiffness at the static "
           "load plus the pass's dynamic contact force |k1 + i omega c1| a1; E = (1 - nu^2) "
           "E*, nu = poisson_ratio; docs/map_method.md); empty without k1 or without "
           "drum_width_m and drum_radius_m"),
    Column("modulus_low_mn_per_m2", "MN/m²", "lower end of its 95 % interval: the k1 "
           "interval, the secant reading of k1 (about 9 % higher) and the formula's 12 % "
           "tolerance, in quadrature"),
    Column("modulus_high_mn_per_m2", "MN/m²", "upper end of its 95 % interval"),
    Column("poisson_ratio", "", "the soil's Poisson ratio of the modulus: that of the lot "
           "holding most of the pass's cells (--lot FILE), default 0.3"),
    Column("lot", "", "with --lot FILE: the lot holding most of the pass's cells", "str"),
    Column("t_start_utc", "", "start of the pass window as UTC time; empty when the log's "
           "clock is not absolute (a CSV export timed from its start)", "datetime64[us, UTC]"),
    Column("t_end_utc", "", "end of the pass window as UTC time; empty as t_start_utc",
           "datetime64[us, UTC]"),
    # -- the fit's extra columns (pipeline.fit.passfit.EXTRA_COLUMNS) -------------
    Column("advice", "", "operating advice from the design check, in words", "str"),
    Column("ccv", "%", "continuous compaction value of the steady part (harmonics "
           "0.5 to 3 against 0.5 and 1)"),
    Column("cmv", "", "compaction meter value of the steady part (2nd harmonic over the "
           "fundamental, scaled)"),
    Column("contact_force_amplitude_n", "N", "order-1 amplitude of the dynamic soil force at "
           "omega_op, from the drum's balance |m0r w^2 + m1 w^2 X1 + F2| with the measured "
           "a1_op and the phase of the model at k1 (k1_contact where contact is lost): the "
           "load at which k1 was measured, for telling a soil's amplitude dependence"),
    Column("fit_residual_rms_mps2", "m/s^2", "RMS of the fit's envelope residual"),
    Column("interval_method", "", "how the k1 interval was built", "str"),
    Column("isolation_ok", "", "isolation_pct >= 95; empty when isolation is unknown",
           "boolean"),
    Column("k1_kb_n_per_m", "N/m", "contact-force stiffness of the drum alone "
           "(Anderegg and Kaufmann's k_B style), beside the 3-DOF k1"),
    Column("k1_loss_factor_n_per_m", "N/m", "k1 of the sweeps refitted under a "
           "frequency-independent loss factor instead of a dashpot (c1 = eta k1 / omega): "
           "the other end of the damping law; the interval reaches it where damping_law is "
           "either"),
    Column("damping_law", "", "the soil's damping law as the sweeps' amplitudes tell it: "
           "viscous or loss_factor where the other law's refit misfits by a likelihood "
           "ratio over 25 (k1 is then that law's), either where they cannot tell (k1 is "
           "the viscous fit's, its interval reaching k1_loss_factor_n_per_m)", "str"),
    Column("k1_contact_n_per_m", "N/m", "k1 of the unilateral-contact model fitted through "
           "the contact loss (loss_of_contact passes); empty, with the reason in warnings, "
           "where that model does not determine it (double jump, chaotic motion)"),
    Column("k1_contact_low_n_per_m", "N/m", "lower end of the 95 % interval of k1_contact"),
    Column("k1_contact_high_n_per_m", "N/m", "upper end of the 95 % interval of k1_contact"),
    Column("k1_stiffer_than_n_per_m", "N/m", "lower bound of k1 for a pass whose sweep "
           "stayed below the drum-soil resonance (not_identifiable): the k1 at which "
           "omega_n3 = omega_max_rad_s / 1.2; empty otherwise"),
    Column("k1_linear_n_per_m", "N/m", "the linear fit's k1 where the pass lost contact "
           "(biased: the linear model does not hold there)"),
    Column("k1_rel_std", "", "1-sigma relative uncertainty of k1 behind the interval, all "
           "sources"),
    Column("k1_rel_std_noise", "", "the noise's share of k1_rel_std"),
    Column("k1_rel_std_tracking", "", "the tracker's share (time base, frequency error)"),
    Column("k1_rel_std_sensors", "", "the drum gain's and m0r's share (the amplitude scale's "
           "prior)"),
    Column("k1_rel_std_machine", "", "the machine file's tolerances' share (m1 above all)"),
    Column("k1_rel_std_pass", "", "noise and tracking: the part that differs from pass to "
           "pass (compaction gains use it)"),
    Column("k1_rel_std_shared", "", "sensors and machine: the part the passes of a file share"),
    Column("k1_budget_top", "", "the machine key that limits k1 most, with its 1-sigma share",
           "str"),
    Column("k1_up_n_per_m", "N/m", "k1 of the run-up fitted alone"),
    Column("k1_up_low_n_per_m", "N/m", "lower end of the run-up's 95 % interval"),
    Column("k1_up_high_n_per_m", "N/m", "upper end of the run-up's 95 % interval"),
    Column("k1_down_n_per_m", "N/m", "k1 of the run-down fitted alone"),
    Column("k1_down_low_n_per_m", "N/m", "lower end of the run-down's 95 % interval"),
    Column("k1_down_high_n_per_m", "N/m", "upper end of the run-down's 95 % interval"),
    Column("k1_ends_z", "", "run-up against run-down: their difference in standard deviations"),
    Column("drum_scale", "", "fitted drum amplitude against m0r omega^2 / m1 of the machine "
           "file (sensor gain and m0r); 1 when they are as stated"),
    Column("drum_scale_rel_std", "", "1-sigma of drum_scale, relative"),
    Column("fit_gof_ratio", "", "goodness of fit: residuals over what the pass's noise, the "
           "tolerances and the tracker explain"),
    Column("fit_gof_limit", "", "the ratio beyond which the pass is model_misfit"),
    Column("noise_rms_mps2", "m/s^2", "the envelope's noise measured in the pass"),
    Column("liftoff_fraction_sweep", "", "fraction of the run-up and run-down frames judged "
           "lifted off"),
    Column("operating_mode", "", "continuous_contact, partial_uplift, double_jump or chaotic "
           "(rocking is not observable with one drum sensor)", "str"),
    Column("k1_sdof_n_per_m", "N/m", "the 1-DOF reading m1 * omega_peak^2"),
    Column("lag_correction_s", "s", "fitted correction of the excitation's time base"),
    Column("liftoff_fraction", "", "fraction of steady-operation frames judged lifted off"),
    Column("low_modes_in_band", "", "omega_n1 and omega_n2 lie in the 10-60 rad/s band",
           "boolean"),
    Column("n_effective", "", "effective number of independent residuals in the fit"),
    Column("n_frames_used", "", "decimated residuals in the fit (empty without a fit)",
           "Int64"),
    Column("omega_max_rad_s", "rad/s", "highest excitation frequency of the pass"),
    Column("omega_peak_rad_s", "rad/s", "measured drum resonance peak, run-up and run-down "
           "averaged"),
    Column("operating_ratio", "", "omega_op / omega_n3"),
    Column("pickup_lag_s", "s", "estimated lag of the vibrator speed pickup"),
    Column("post_resonance_ok", "", "omega_op >= 1.5 omega_n3 (post-resonant operation)",
           "boolean"),
    Column("recommended_rpm", "rpm", "vibrator setting advised: 2 omega_n3, or the highest "
           "speed below it without lift-off and within rpm_max; empty when no raise is advised"),
    Column("rmv", "", "resonance meter value of the steady part (half harmonic over the "
           "fundamental, scaled)"),
    Column("sensors", "", "full, reduced (a frame sensor missing) or drum_only", "str"),
    Column("zeta1", "", "damping ratio of the drum-on-soil spring, c1 / (2 sqrt(k1 m1))"),
    Column("k1_track_median_n_per_m", "N/m", "median of the pass's stiffness track "
           "(k1_track.*)"),
    Column("k1_track_min_n_per_m", "N/m", "least k1 along the pass's track"),
    Column("k1_track_max_n_per_m", "N/m", "greatest k1 along the pass's track"),
    Column("k1_track_cv", "", "coefficient of variation of the track's k1 (SD over mean)"),
    Column("k1_track_points", "", "track points with a value", "Int64"),
    Column("k1_track_weak_fraction", "", "share of those points flagged weak"),
    Column("k1_track_heterogeneity", "", "RMS of the track's log k1 about its median over "
           "the RMS of its short-lag noise (half the mean squared difference of points 0.5 s "
           "apart): about 1 on even soil; above a threshold that falls with the track's "
           "length (1 % false alarms on even soil) the pass gets a warning that the soil "
           "varies along the lane; empty for a track of fewer than 30 pairs of points"),
    Column("k1_track_basis", "", "where the track's c1 and amplitude scale came from: sweep, "
           "file, declared or prior", "str"),
    Column("k1_track_sweep_z", "", "largest disagreement of the track's first or last second "
           "with the run-up's or run-down's own k1, in their combined standard deviation "
           "(the pass's own sweep, ok passes); empty when no end compares"),
    Column("k1_track_systematic", "", "relative error of the drum's response that disagreement "
           "implies (1-sigma), carried by every track point as g times it (g its sensitivity "
           "|d log k1 / d log X1|) in k1_rel_std_shared; 0 when the ends agree within 1.96"),
)

#: ``k1_track.csv`` / ``k1_track.parquet``: one row per point of a pass's stiffness track.
TRACK_TABLE: tuple[Column, ...] = (
    Column("source", "", "input file name (of a recording across rotated files, its first "
           "file)", "str"),
    Column("pass", "", "pass number within the recording", "int64"),
    Column("t_s", "s", "time of the point, from the recording's first sample"),
    Column("t_utc", "", "absolute time of the point (UTC; empty when the log's clock is "
           "relative)", "datetime64[us, UTC]"),
    Column("k1_n_per_m", "N/m", "soil stiffness at the point; empty where the point has no "
           "value (flag invalid or lifted)"),
    Column("k1_low_n_per_m", "N/m", "lower end of the point's 95 % interval"),
    Column("k1_high_n_per_m", "N/m", "upper end of the point's 95 % interval"),
    Column("c1_ns_per_m", "N s/m", "soil damping at the point: the sweep fit's (amplitude) or "
           "measured (pulse)"),
    Column("omega_rad_s", "rad/s", "excitation frequency at the point"),
    Column("evidence", "", "amplitude (the drum's order-1 amplitude, c1 and scale from the "
           "sweeps) or pulse (the drum's response relative to the force's phase)", "str"),
    Column("flag", "", "good; weak (the 95 % interval reaches more than 25 % of k1 to a "
           "side: too wide to tell one pass from the next); lifted (contact lost); invalid (no usable data)", "str"),
    Column("basis", "", "where c1 and the amplitude scale came from: sweep (the pass's own), "
           "file (the file's other passes), declared, or prior", "str"),
    Column("k1_rel_std_pass", "", "1-sigma of log k1 that differs from point to point (noise, "
           "tracking)"),
    Column("k1_rel_std_shared", "", "1-sigma of log k1 the pass's points share (sweep fit's c1 "
           "and scale, machine file, pulse reference, and the sweep's disagreement with the "
           "track's ends: k1_track_systematic)"),
)

BY_NAME = {c.name: c for c in COLUMNS}
#: Columns of UTC times (ISO 8601 text in CSV, timestamps in Parquet).
UTC_COLUMNS = tuple(c.name for c in COLUMNS if c.pandas.startswith("datetime64"))


def describe(name: str) -> tuple[str, str]:
    """``(unit, description)`` of a column; ``("", "")`` when it is not documented."""
    c = BY_NAME.get(name)
    return (c.unit, c.description) if c is not None else ("", "")


def undocumented(names) -> list[str]:
    """The names not in ``COLUMNS``, in order."""
    return [n for n in names if n not in BY_NAME]


def markdown() -> str:
    """The text of ``docs/outputs.md``."""
    lines = [
        "# The pass tables",
        "",
        "<!-- generated by `python -m pipeline.outputs.tables.columns --write docs/outputs.md`"
        " from pipeline/outputs/tables/columns.py; edit that table, not this file -->",
        "",
        "`passes.csv` and `passes.parquet` hold one row per pass, the contract's columns "
        "first. In Parquet each field carries its `unit` and `description` as field "
        "metadata (`pyarrow.parquet.read_schema(path).field(name).metadata`).",
        "",
        "Empty values are empty CSV fields and Parquet nulls. `pandas.read_parquet` gives "
        "the dtypes below without options: yes/no columns as pandas' nullable `boolean` "
        "(`<NA>` where unknown), whole numbers that may be empty as `Int64`, UTC times as "
        "`datetime64[us, UTC]`. In the CSV, yes/no is `true`/`false` and times are ISO 8601 "
        "(`2026-12-17T09:30:00.000000Z`); plain `pd.read_csv` gives a yes/no column with an "
        "empty value as `object`, so read it as "
        "`pd.read_csv(path, dtype_backend='numpy_nullable', "
        "parse_dates=['t_start_utc', 't_end_utc'])` for the same dtypes.",
        "",
        "| column | unit | pandas dtype | description |",
        "|---|---|---|---|",
    ]
    lines += [f"| `{c.name}` | {c.unit or '-'} | `{c.pandas}` | {c.description} |"
              for c in COLUMNS]
    lines += [
        "",
        "# The stiffness track",
        "",
        "`k1_track.csv` and `k1_track.parquet` hold one row per point of each pass's "
        "stiffness track: k1 every 0.1 s of steady operation, each point averaging about "
        "0.28 s of response (method in `docs/method.md`). Units and descriptions are in the "
        "Parquet field metadata as for the pass tables.",
        "",
        "While `live` runs, `k1_track_open.csv` and `k1_track_open.parquet` hold, with the "
        "same columns, the provisional points of the pass still being driven; they are "
        "replaced by the pass's rows in `k1_track.*` when it closes and removed when `live` "
        "ends (`docs/live.md`).",
        "",
        "| column | unit | pandas dtype | description |",
        "|---|---|---|---|",
    ]
    lines += [f"| `{c.name}` | {c.unit or '-'} | `{c.pandas}` | {c.description} |"
              for c in TRACK_TABLE]
    lines += map_markdown()
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pipeline.outputs.tables.columns",
                                description="write docs/outputs.md from the column table")
    p.add_argument("--write", metavar="FILE", help="write the Markdown to FILE (else stdout)")
    args = p.parse_args(argv)
    if args.write:
        atomic_write_text(args.write, markdown())
    else:
        sys.stdout.write(markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())

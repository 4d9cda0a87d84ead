"""The fit stage's columns beyond the contract's, and how a fit fills them."""

from __future__ import annotations

import math

from ..results.fit import CONTRACT_COLUMNS, K1Fit

#: The stiffness track's statistics in a pass's row (:mod:`.track_pass`).
TRACK_COLUMNS = ("k1_track_median_n_per_m", "k1_track_min_n_per_m", "k1_track_max_n_per_m",
                 "k1_track_cv", "k1_track_points", "k1_track_weak_fraction",
                 "k1_track_heterogeneity", "k1_track_basis", "k1_track_sweep_z",
                 "k1_track_systematic")

#: Budget columns: 1-sigma of ``log k1`` (relative) by source (:mod:`.summary`).
BUDGET_COLUMNS = {
    "k1_rel_std_noise": "noise",
    "k1_rel_std_tracking": "tracking",
    "k1_rel_std_sensors": "sensors",
    "k1_rel_std_machine": "machine",
    "k1_rel_std_pass": "pass",
    "k1_rel_std_shared": "shared",
}
ENDS_COLUMNS = ("k1_up_n_per_m", "k1_up_low_n_per_m", "k1_up_high_n_per_m", "k1_down_n_per_m",
                "k1_down_low_n_per_m", "k1_down_high_n_per_m", "k1_ends_z")

#: Extra columns after the contract's, in name order (a stable order however a
#: row is stored and read back); ``warnings`` and ``k1_evidence`` are contract v2's.
EXTRA_COLUMNS = tuple(sorted((
    "advice", "ccv", "cmv", "damping_law", "contact_force_amplitude_n", "fit_residual_rms_mps2", "interval_method", "isolation_ok",
    "k1_kb_n_per_m", "k1_loss_factor_n_per_m", "k1_contact_n_per_m", "k1_contact_low_n_per_m", "k1_contact_high_n_per_m",
    "k1_linear_n_per_m", "k1_rel_std", "k1_stiffer_than_n_per_m", "k1_sdof_n_per_m", "k1_budget_top",
    "lag_correction_s", "liftoff_fraction", "liftoff_fraction_sweep", "low_modes_in_band",
    "n_effective", "n_frames_used", "omega_max_rad_s", "omega_peak_rad_s", "operating_mode",
    "operating_ratio", "pickup_lag_s", "post_resonance_ok", "recommended_rpm", "rmv",
    "sensors", "zeta1", "drum_scale", "drum_scale_rel_std", "fit_gof_ratio", "fit_gof_limit",
    "noise_rms_mps2", "warnings", "k1_evidence", "m0r_kgm", "m0r_evidence", *BUDGET_COLUMNS,
    *ENDS_COLUMNS,
    *TRACK_COLUMNS,
)))
_TEXT = ("source", "status", "message", "interval_method", "advice", "operating_mode",
         "damping_law",
         "warnings", "k1_evidence", "k1_budget_top", "sensors", "k1_track_basis",
         "m0r_evidence")


def empty_row(source: str, window) -> dict[str, object]:
    """A row with every column, NaN or empty text, and the pass window."""
    row: dict[str, object] = {c: math.nan for c in CONTRACT_COLUMNS + EXTRA_COLUMNS}
    row.update({c: "" for c in _TEXT})
    row["source"] = source
    row["pass"] = int(window.index)
    row["t_start_s"] = float(window.t_start_s)
    row["t_end_s"] = float(window.t_end_s)
    return row


def fill_budget(row: dict, fit: K1Fit) -> None:
    """The fit's figures that hold whatever the status: budget, scale, adequacy."""
    row.update(zeta1=fit.zeta1, k1_rel_std=fit.k1_rel_std, interval_method=fit.interval_method,
               lag_correction_s=fit.lag_correction_s, n_frames_used=fit.n_frames_used,
               n_effective=fit.n_effective, fit_residual_rms_mps2=fit.residual_rms_mps2,
               drum_scale=fit.scale, drum_scale_rel_std=fit.scale_rel_std,
               fit_gof_ratio=fit.gof_ratio, fit_gof_limit=fit.gof_limit,
               noise_rms_mps2=fit.noise_rms_mps2)
    for col, key in BUDGET_COLUMNS.items():
        row[col] = float(fit.budget.get(key, math.nan))
    per_key = {k.split(":", 1)[1]: v for k, v in fit.budget.items()
               if k.startswith("machine:")}
    if per_key:
        top = max(per_key, key=per_key.get)
        row["k1_budget_top"] = f"{top} ({100 * per_key[top]:.1f} %)"


def fill_ends(row: dict, fit: K1Fit) -> None:
    """Run-up and run-down fitted apart, and their disagreement."""
    for name in ("up", "down"):
        end = fit.ends.get(name)
        if end is not None:
            row[f"k1_{name}_n_per_m"], row[f"k1_{name}_low_n_per_m"], \
                row[f"k1_{name}_high_n_per_m"] = (float(v) for v in end)
    row["k1_ends_z"] = float(fit.ends.get("z", math.nan))

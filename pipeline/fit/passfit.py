"""One pass from stage results to its row of ``passes.csv``: the status, the
``k1`` fit with its interval, the operating point, the advice and the 1-DOF
readings."""

from __future__ import annotations

import math

import numpy as np

from pipeline.model import Machine, design_check, k1_for_omega_n3, natural_modes, omega_n3
from pipeline.spectral import find_peaks

from .readings import (
    fitted_curve,
    k1_contact_n_per_m,
    k1_sdof_n_per_m,
    liftoff_warning,
    operating_point,
)
from .timefit import fit_k1
from .types import CONTRACT_COLUMNS, PassResult

#: The sweep must reach this multiple of ``omega_n3`` for the resonance to be
#: crossed with margin (the envelope's fall beyond the peak carries ``c1``).
MIN_CROSSING_RATIO = 1.2
#: Time the sweeps together spend within +-20 % of ``omega_n3`` (s), below which
#: the crossing is too brief to separate ``k1`` from the damping.
MIN_TIME_NEAR_RESONANCE_S = 0.1
#: Relative 1-sigma of ``k1`` above which the fit is called degenerate.
MAX_K1_REL_STD = 0.05
#: Relative 1-sigma of ``k1`` above which a pass whose excitation comes from the
#: drum alone (no pickup) is not ``ok``: the excitation phase is then rebuilt
#: from the drum's response through the fitted model (pipeline.fit.phase), a
#: step whose error the interval does not carry; on 22 simulated drum-only
#: run-ups the error stayed below 0.6 % and inside the interval, so this is a margin.
MAX_K1_REL_STD_DRUM_ONLY = 0.01
#: Prior 1-sigma of the fit's time-base correction when the tracker could not
#: estimate the pickup lag (s): the contract's "tens of ms" of lag, uncorrected.
UNKNOWN_LAG_STD_S = 0.03
#: Lift-off frames in steady operation above which the linear model fails.
MAX_LIFTOFF_FRACTION = 0.05
#: Lowest frequency at which a response-curve peak is taken for the drum mode
#: (rad/s): the chassis modes lie below about 60 rad/s on a sound design.
MIN_PEAK_OMEGA_RAD_S = 40.0

#: Extra columns after the contract's, in name order (a stable order however a
#: row is stored and read back).
EXTRA_COLUMNS = (
    "advice", "ccv", "cmv", "fit_residual_rms_mps2", "interval_method", "isolation_ok",
    "k1_contact_n_per_m", "k1_linear_n_per_m", "k1_rel_std", "k1_sdof_n_per_m",
    "lag_correction_s", "liftoff_fraction", "low_modes_in_band", "n_effective",
    "n_frames_used", "omega_max_rad_s", "omega_peak_rad_s", "operating_ratio", "pickup_lag_s",
    "post_resonance_ok", "recommended_rpm", "rmv", "sensors", "zeta1",
)


def _empty_row(source: str, window) -> dict[str, object]:
    row: dict[str, object] = {c: math.nan for c in CONTRACT_COLUMNS + EXTRA_COLUMNS}
    row.update(source=source, status="", message="", interval_method="", advice="")
    row["pass"] = int(window.index)
    row["t_start_s"] = float(window.t_start_s)
    row["t_end_s"] = float(window.t_end_s)
    return row


def _sensors(quality) -> str:
    """``full``, ``reduced`` (one frame sensor missing or unusable: chassis heave
    and pitch are not resolved) or ``drum_only`` (no chassis motion, no isolation)."""
    if quality is None:
        return "full"
    if getattr(quality, "drum_only", False):
        return "drum_only"
    return "reduced" if getattr(quality, "reduced", False) else "full"


def peak_omega_rad_s(curves) -> float:
    """Frequency of the measured drum-displacement resonance peak, averaged over
    run-up and run-down (their sweep lags shift it opposite ways): per curve the
    largest of the spectral stage's peaks above the chassis modes. NaN without
    one (a fast sweep seen through the order tracker's low-pass may show none)."""
    found = []
    for c in curves or ():
        peaks = [p for p in find_peaks(c) if p.omega_rad_s >= MIN_PEAK_OMEGA_RAD_S]
        if peaks:
            found.append(max(peaks, key=lambda p: p.amplitude_m).omega_rad_s)
    return float(np.mean(found)) if found else float("nan")


def _k1_init(machine: Machine, omega_peak: float) -> float | None:
    if not np.isfinite(omega_peak):
        return None
    try:
        return k1_for_omega_n3(machine, omega_peak)
    except ValueError:
        return None


def _liftoff_in_steady(indicators, steady) -> tuple[float, float | None]:
    """Fraction of steady-operation frames judged lifted off (the decision), and
    the first lift-off in the pass (the message's "when")."""
    if indicators is None:
        return 0.0, None
    t, lo = np.asarray(indicators.t_s), np.asarray(indicators.liftoff, bool)
    sel = (t >= steady[0]) & (t < steady[1]) if steady is not None else np.ones(t.size, bool)
    frac = float(np.mean(lo[sel])) if sel.any() else float(indicators.liftoff_fraction)
    first = indicators.liftoff_first_s
    if first is None and lo.any():
        first = float(t[lo][0])
    return frac, (None if first is None else float(first))


def _sample_arrays(recording, window, excitation):
    ch = recording.channels.get("drum_accel")
    if ch is None:
        return None
    w = ch.window(window.t_start_s, window.t_end_s)
    if len(w) < 10:
        return None
    t = w.times_s()
    return (t, np.asarray(w.values, float), w.valid, excitation.theta_at(t),
            excitation.omega_at(t), np.interp(t, excitation.t_s, excitation.domega_rad_s2))


def _time_near(t, omega, wn3, segments) -> float:
    dt = float(np.median(np.diff(t)))
    near = np.abs(omega / wn3 - 1.0) <= 0.2
    inside = np.zeros(t.size, bool)
    for a, b in segments:
        inside |= (t >= a) & (t < b)
    return float(np.count_nonzero(near & inside) * dt)


def fit_pass(recording, window, quality, excitation, orders, chassis, indicators,
             curves) -> PassResult:
    """Status, ``k1`` and everything else of one pass's row.

    Parameters
    ----------
    recording : pipeline.recording.Recording
        Source of the drum samples and the machine.
    window : pipeline.recording.PassWindow
    quality : pipeline.segment.PassQuality
        Its ``bad_data`` and ``reason`` decide ``bad_data``.
    excitation : pipeline.tracking.types.Excitation
    orders : pipeline.tracking.types.OrderAmplitudes
        Not used by the fit itself (it demodulates the samples); kept for the
        interface.
    chassis : pipeline.tracking.types.ChassisMotion or None
        Operating amplitudes.
    indicators : pipeline.spectral.types.Indicators or None
        CMV, RMV, CCV and the lift-off signature.
    curves : list of pipeline.spectral.types.ResponseCurve
        Measured response curves: the resonance peak (first guess, 1-DOF reading).

    Returns
    -------
    PassResult
    """
    source = recording.source
    machine = recording.machine
    row = _empty_row(source, window)
    warnings: list[str] = []
    if indicators is not None:
        row.update(cmv=float(indicators.cmv_steady), rmv=float(indicators.rmv_steady),
                   ccv=float(indicators.ccv_steady))
    row["pickup_lag_s"] = float(excitation.pickup_lag_s) if excitation is not None else math.nan
    row["sensors"] = _sensors(quality)
    if quality is not None and getattr(quality, "reduced", False):
        # the contract's message says why a status is not ok; a reduced pass can
        # be ok, so its reason goes with the warnings and the sensors column
        notes = [n for n in getattr(quality, "notes", ()) if "accel" in n]
        warnings.append(f"{source}: pass {window.index}: {row['sensors']} analysis"
                        + (f" ({'; '.join(notes)})" if notes else ""))
    op = operating_point(excitation, chassis, window.steady) if excitation is not None else None
    if op is not None:
        row.update(omega_op_rad_s=op.omega_op_rad_s, a1_op_mm=op.a1_op_m * 1e3,
                   ax_op_mm=op.ax_op_m * 1e3, aphi_op_rad=op.aphi_op_rad,
                   isolation_pct=op.isolation_pct)
    omega_peak = peak_omega_rad_s(curves)
    row["omega_peak_rad_s"] = omega_peak

    def done(status: str, message: str, fitted=None) -> PassResult:
        row["status"], row["message"] = status, message
        return PassResult(source, int(window.index), status, message, row, fitted,
                          tuple(warnings))

    if window.incomplete:
        return done("incomplete", f"the log ends inside the pass (at t={window.t_end_s:.3f} s, "
                                  f"{recording.iso(window.t_end_s)})")
    if quality is not None and getattr(quality, "bad_data", False):
        for key in ("a1_op_mm", "ax_op_mm", "aphi_op_rad", "isolation_pct"):
            row[key] = math.nan  # amplitudes of unusable data are no reading
        return done("bad_data", getattr(quality, "reason", "") or "too much of the pass is unusable")
    if machine is None:
        return done("bad_data", "no machine parameters: the model cannot be fitted")
    if excitation is None or not np.any(excitation.vibrating):
        return done("not_identifiable", "vibration never on in this pass")
    arrays = _sample_arrays(recording, window, excitation)
    if arrays is None:
        return done("bad_data", "no drum accelerometer samples in the pass")
    t, acc, valid, theta, omega, domega = arrays
    segments = [s for s in (window.run_up, window.run_down) if s is not None]
    drum_only = bool(getattr(excitation, "drum_referenced", False))
    if drum_only:
        # without a pickup the speed is the drum's phase rate; on a run-down the
        # drum's ringing at its natural frequency outlasts the forced response
        # below resonance and the reading follows the ringing, not the shaft
        segments = [window.run_up] if window.run_up is not None else []
    k1_init = _k1_init(machine, omega_peak)
    omega_max = float(np.max(excitation.omega_rad_s[excitation.vibrating]))
    row["omega_max_rad_s"] = omega_max

    frac, first = _liftoff_in_steady(indicators, window.steady)
    row["liftoff_fraction"] = frac
    liftoff = frac > MAX_LIFTOFF_FRACTION
    if not segments:
        if liftoff:
            return done("loss_of_contact", _liftoff_message(recording, frac, first))
        if drum_only and window.run_down is not None:
            return done("not_identifiable", "no speed pickup and no run-up in the pass: on a "
                                            "run-down the drum's own ringing hides the shaft "
                                            "speed")
        return done("not_identifiable", "no run-up or run-down in the pass: the sweep through "
                                        "the resonance is missing")
    if k1_init is not None and omega_max < MIN_CROSSING_RATIO * omega_n3(machine, k1_init):
        if liftoff:
            return done("loss_of_contact", _liftoff_message(recording, frac, first))
        return done("not_identifiable", _not_crossed(omega_max, omega_n3(machine, k1_init)))
    lag_std = float(excitation.pickup_lag_std_s)
    if not np.isfinite(lag_std) and not drum_only:
        # the tracker could not measure the pickup lag (a single short sweep
        # above resonance): the fit still corrects the time base, from the
        # run-up's and run-down's opposite shifts, under a broad prior
        lag_std = UNKNOWN_LAG_STD_S
    fit = fit_k1(machine, t, acc, valid, theta, omega, domega, segments, k1_init,
                 lag_std_s=lag_std,
                 omega_std_rad_s=np.interp(t, excitation.t_s, excitation.omega_std_rad_s),
                 phase_from_drum=bool(getattr(excitation, "drum_referenced", False)))
    if fit is None:
        if liftoff:
            return done("loss_of_contact", _liftoff_message(recording, frac, first))
        return done("not_identifiable", "too few usable samples in the run-up and run-down")
    k1, c1 = fit.k1_n_per_m, fit.c1_ns_per_m
    wn = natural_modes(machine, k1).omega_n_rad_s
    row.update(zeta1=fit.zeta1, k1_rel_std=fit.k1_rel_std, interval_method=fit.interval_method,
               lag_correction_s=fit.lag_correction_s, n_frames_used=fit.n_frames_used,
               n_effective=fit.n_effective, fit_residual_rms_mps2=fit.residual_rms_mps2)
    curve = fitted_curve(machine, k1, c1, omega_max)
    if liftoff:
        # the linear model does not hold: keep its k1 only as a flagged extra
        row["k1_linear_n_per_m"] = k1
        return done("loss_of_contact", _liftoff_message(recording, frac, first), curve)
    near = _time_near(t, omega, wn[2], segments)
    if omega_max < MIN_CROSSING_RATIO * wn[2]:
        return done("not_identifiable", _not_crossed(omega_max, wn[2]))
    if drum_only and (
            not fit.converged or fit.k1_rel_std > MAX_K1_REL_STD_DRUM_ONLY):
        # the drive's phase was rebuilt from the drum through the model itself;
        # a loose fit gets the number only with its wide interval
        row.update(k1_n_per_m=k1, k1_low_n_per_m=fit.k1_low_n_per_m,
                   k1_high_n_per_m=fit.k1_high_n_per_m)
        return done("not_identifiable", (
            "no speed pickup in the pass: the excitation comes from the drum alone and k1 "
            f"is determined only to +-{100 * 1.96 * fit.k1_rel_std:.1f} %"), curve)
    row.update(c1_ns_per_m=c1, omega_n1_rad_s=wn[0], omega_n2_rad_s=wn[1], omega_n3_rad_s=wn[2])
    if not fit.converged or fit.k1_rel_std > MAX_K1_REL_STD or near < MIN_TIME_NEAR_RESONANCE_S:
        why = ("the fit did not converge" if not fit.converged else
               f"the sweep spent only {near:.2f} s near the resonance" if
               near < MIN_TIME_NEAR_RESONANCE_S else
               f"k1 is determined only to +-{100 * 1.96 * fit.k1_rel_std:.0f} %")
        # an honest, wide interval instead of a point one might trust
        row.update(k1_n_per_m=k1, k1_low_n_per_m=fit.k1_low_n_per_m,
                   k1_high_n_per_m=fit.k1_high_n_per_m)
        return done("not_identifiable", why, curve)
    row.update(k1_n_per_m=k1, k1_low_n_per_m=fit.k1_low_n_per_m,
               k1_high_n_per_m=fit.k1_high_n_per_m)
    if np.isfinite(omega_peak):
        # the 1-DOF reading only where the 3-DOF one stands beside it
        row["k1_sdof_n_per_m"] = k1_sdof_n_per_m(machine, omega_peak)
    if op is not None and np.isfinite(op.omega_op_rad_s):
        _advice(row, machine, k1, c1, op)
        w = liftoff_warning(machine, k1, c1, op.omega_op_rad_s)
        if w:
            warnings.append(f"{source}: pass {window.index}: {w}")
    return done("ok", "", curve)


def _advice(row: dict, machine: Machine, k1: float, c1: float, op) -> None:
    chk = design_check(machine, k1, op.omega_op_rad_s, c1)
    row.update(operating_ratio=chk.operating_ratio, recommended_rpm=chk.recommended_rpm,
               post_resonance_ok=chk.post_resonance_ok, low_modes_in_band=chk.low_modes_in_band,
               k1_contact_n_per_m=k1_contact_n_per_m(machine, op.omega_op_rad_s, op.a1_op_m,
                                                     k1, c1))
    iso = op.isolation_pct
    row["isolation_ok"] = bool(iso >= 95.0) if np.isfinite(iso) else math.nan
    parts = []
    if not chk.post_resonance_ok:
        parts.append(f"omega_op = {chk.operating_ratio:.2f} omega_n3, below 1.5: raise the "
                     f"vibrator to {chk.recommended_rpm:.0f} rpm (2 omega_n3)")
    elif not chk.recommended_ok:
        parts.append(f"omega_op = {chk.operating_ratio:.2f} omega_n3: post-resonant; "
                     f"{chk.recommended_rpm:.0f} rpm would give the recommended 2 omega_n3")
    else:
        parts.append(f"omega_op = {chk.operating_ratio:.2f} omega_n3: post-resonant as advised")
    if np.isfinite(iso) and iso < 95.0:
        parts.append(f"chassis isolation {iso:.1f} % is below 95 %")
    if not chk.low_modes_in_band:
        wn = chk.omega_n_rad_s
        parts.append(f"omega_n1, omega_n2 = {wn[0]:.1f}, {wn[1]:.1f} rad/s lie outside 10-60 rad/s")
    row["advice"] = "; ".join(parts)


def _not_crossed(omega_max: float, wn3: float) -> str:
    return (f"the sweep reached {omega_max:.1f} rad/s, below {MIN_CROSSING_RATIO} x omega_n3 "
            f"= {MIN_CROSSING_RATIO * wn3:.1f} rad/s: the resonance was not crossed with margin")


def _liftoff_message(recording, frac: float, first: float | None) -> str:
    when = "" if first is None else f" from t={first:.3f} s ({recording.iso(first)})"
    return (f"the drum lifts off the soil{when}, in {100 * frac:.0f} % of steady operation: "
            "the linear model does not apply")

"""One pass from stage results to its row of ``passes.csv``: the status, the
``k1`` fit with its interval and budget, the operating point, the advice and
the 1-DOF readings."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pipeline.model import Machine, k1_for_omega_n3, natural_modes, omega_n3
from pipeline.model.priors import widened_high
from pipeline.model.tolerances import scale_tolerance
from pipeline.spectral import find_peaks
from pipeline.spectral.indicators import judged_indicators

from ..model.priors import Z95
from ..results.fit import PassResult
from .advice import operating_advice
from .amplitude import PassSetting, setting_track_points
from .columns import EXTRA_COLUMNS, empty_row, fill_budget, fill_ends
from .contact import contact_message, judge_contact
from .law_pass import c1_at_op, under_law
from .pass_contact import contact_k1
from .pass_setting import settle_setting, sweep_fit
from .readings import (
    contact_force_amplitude_n,
    fitted_curve,
    k1_sdof_n_per_m,
    liftoff_warning,
    operating_point,
)
from .track import basis_from_fit
from .track_pass import attach_track
from .track_points import track_points
from .verdict import judge_fit

__all__ = ["EXTRA_COLUMNS", "fit_pass", "peak_omega_rad_s"]

#: The sweep must reach this multiple of ``omega_n3`` for the resonance to be
#: crossed with margin (the envelope's fall beyond the peak carries ``c1``).
MIN_CROSSING_RATIO = 1.2
#: Time the sweeps together spend within +-20 % of ``omega_n3`` (s), below which
#: the crossing is too brief to separate ``k1`` from the damping.
MIN_TIME_NEAR_RESONANCE_S = 0.1
#: Relative 1-sigma of ``k1`` above which a pass whose excitation comes from the
#: drum alone (no pickup) is not ``ok``: the excitation phase is then rebuilt
#: from the drum's response through the fitted model (pipeline.fit.phase), a
#: step whose error the interval does not carry; on 22 simulated drum-only
#: run-ups the error stayed below 0.6 % and inside the interval, so this is a margin.
MAX_K1_REL_STD_DRUM_ONLY = 0.01
#: Prior 1-sigma of the fit's time-base correction when the tracker could not
#: estimate the pickup lag (s): the contract's "tens of ms" of lag, uncorrected.
UNKNOWN_LAG_STD_S = 0.03
#: Sweep frames below this fraction of the measured resonance are not judged
#: for lift-off (:func:`.contact.judge_contact`: free ringing, and too little force).
RINGING_FRACTION = 0.8
#: Lowest frequency at which a response-curve peak is taken for the drum mode
#: (rad/s): the chassis modes lie below about 60 rad/s on a sound design.
MIN_PEAK_OMEGA_RAD_S = 40.0


def _sensors(quality) -> str:
    """``full``, ``reduced`` (one frame sensor missing or unusable: chassis heave
    and pitch are not resolved) or ``drum_only`` (no chassis motion, no isolation)."""
    if quality is None:
        return "full"
    if quality.drum_only:
        return "drum_only"
    return "reduced" if quality.reduced else "full"


def _sensors_warning(sensors: str, quality) -> str:
    """One sentence (no ``;``: readers split on it) on the frame sensors a
    reduced analysis goes without."""
    gone = [n.split(":", 1)[0] for n in (quality.notes if quality is not None else ())
            if "accel" in n]
    names = " and ".join(dict.fromkeys(gone)) or "a frame accelerometer"
    if sensors == "drum_only":
        return (f"drum-only analysis: no usable frame accelerometer ({names}), so the "
                "chassis motion and the isolation are not measured")
    return (f"reduced analysis: {names} missing or unusable, so the chassis heave and "
            "pitch are not told apart")


def peak_omega_rad_s(curves, peaks=None) -> float:
    """Frequency of the measured drum-displacement resonance peak, averaged over
    run-up and run-down (their sweep lags shift it opposite ways): per curve the
    largest of the spectral stage's peaks above the chassis modes. NaN without
    one (a fast sweep seen through the order tracker's low-pass may show none).
    ``peaks``: the spectral stage's peaks of ``curves`` (by their direction),
    found here when not given."""
    found = []
    for c in curves or ():
        of_c = find_peaks(c) if peaks is None else [p for p in peaks
                                                      if p.direction == c.direction]
        peaks_c = [p for p in of_c if p.omega_rad_s >= MIN_PEAK_OMEGA_RAD_S]
        if peaks_c:
            found.append(max(peaks_c, key=lambda p: p.amplitude_m).omega_rad_s)
    return float(np.mean(found)) if found else float("nan")


def _k1_init(machine: Machine, omega_peak: float) -> float | None:
    if not np.isfinite(omega_peak):
        return None
    try:
        return k1_for_omega_n3(machine, omega_peak)
    except ValueError:
        return None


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


class _Row:
    """The row under construction and the pass's warnings."""

    def __init__(self, recording, window):
        self.source = recording.source
        self.window = window
        self.row = empty_row(recording.source, window)
        self.warnings: list[str] = []
        self.fit = None  # the sweep fit, once made: the track's basis
        self.file_machine = recording.machine
        self.machine = recording.machine  # the pass's own (setting, vibrating mass)
        self.setting: PassSetting | None = None

    def warn(self, text: str) -> None:
        self.warnings.append(f"{self.source}: pass {self.window.index}: {text}")

    def done(self, status: str, message: str, fitted=None) -> PassResult:
        self.row["status"], self.row["message"] = status, message
        # what bears on the pass's k1 travels in its row (contract v2 "warnings")
        self.row["warnings"] = "; ".join(w.split(": ", 2)[-1] for w in self.warnings)
        if status not in ("ok", "model_misfit"):
            for key in ("omega_n1_rad_s", "omega_n2_rad_s", "omega_n3_rad_s", "c1_ns_per_m"):
                self.row[key] = math.nan  # nothing derived from a fit that claims nothing
        return PassResult(self.source, int(self.window.index), status, message, self.row,
                          fitted, tuple(self.warnings), machine=self.machine)


def _prepare(r: _Row, recording, window, quality, excitation, chassis, indicators):
    """Columns known before the fit; the operating point."""
    row = r.row
    if indicators is not None:
        row.update(cmv=float(indicators.cmv_steady), rmv=float(indicators.rmv_steady),
                   ccv=float(indicators.ccv_steady))
    row["pickup_lag_s"] = float(excitation.pickup_lag_s) if excitation is not None else math.nan
    row["sensors"] = _sensors(quality)
    if quality is not None and quality.reduced:
        r.warn(_sensors_warning(row["sensors"], quality))
    op = operating_point(excitation, chassis, window.steady) if excitation is not None else None
    if op is not None:
        row.update(omega_op_rad_s=op.omega_op_rad_s, a1_op_mm=op.a1_op_m * 1e3,
                   ax_op_mm=op.ax_op_m * 1e3, aphi_op_rad=op.aphi_op_rad,
                   isolation_pct=op.isolation_pct)
    return op


def fit_pass(recording, window, quality, excitation, orders, chassis, indicators,
             curves, peaks=None) -> PassResult:
    """Status, ``k1`` and everything else of one pass's row.

    Parameters
    ----------
    recording : pipeline.recording.Recording
        Source of the drum samples and the machine (with its tolerances).
    window : pipeline.recording.PassWindow
    quality : pipeline.results.segment.PassQuality
        Its ``bad_data`` and ``reason`` decide ``bad_data``.
    excitation : pipeline.results.tracking.Excitation
    orders : pipeline.results.tracking.OrderAmplitudes
        The drum's order 1 in steady operation: the stiffness track (the
        sweep fit demodulates the samples itself).
    chassis : pipeline.results.tracking.ChassisMotion or None
        Operating amplitudes.
    indicators : pipeline.results.spectral.Indicators or None
        CMV, RMV, CCV and the lift-off frames.
    curves : list of pipeline.results.spectral.ResponseCurve
        Measured response curves: the resonance peak (first guess, 1-DOF reading).
    peaks : sequence of pipeline.results.spectral.ResonancePeak, optional
        The spectral stage's peaks of ``curves`` (found again when not given).

    Returns
    -------
    PassResult
    """
    r = _Row(recording, window)
    for w in quality.warnings if quality is not None else ():  # samples found clipped
        r.warn(w)
    if indicators is not None and orders is not None and excitation is not None:
        # contact judged only where the data allow: no clipped frames, no folded orders
        orders, indicators = judged_indicators(orders, excitation, window, recording.machine,
                                               recording.channels.get("drum_accel"))
        if indicators.resolution:
            r.warn(indicators.resolution)
    pts = track_points(orders, excitation, window.steady, indicators)
    result = _fit_pass(r, recording, window, quality, excitation, chassis, indicators, curves,
                       pts, peaks)
    return _tracked(result, r, pts)


def _tracked(result: PassResult, r: _Row, pts) -> PassResult:
    """The result with its stiffness track on its own sweep fit, or holding the
    track's points for the file's other passes to supply ``c1`` and the scale
    (:func:`.track_file.complete_tracks`)."""
    machine = r.machine
    if machine is None or result.status in ("bad_data", "incomplete"):
        return result
    if r.setting is not None:
        pts = setting_track_points(pts, r.setting, r.file_machine)
    if pts is None or not pts.usable.any():
        return result
    basis = basis_from_fit(r.fit)
    if result.status != "ok" or basis is None or pts.phase_absolute:
        # (a pulse track waits for the delay the file's sweeps measure)
        # a sweep the model does not reproduce (soil varying, the drum in the
        # air) biases its scale: the file's sound passes supply it, and this
        # pass's c1 stands with a wider uncertainty (.track_file)
        return replace(result, track_points=pts, track_basis=basis)
    return attach_track(result, machine, pts, basis, no_sweep=False)


def _fit_pass(r: _Row, recording, window, quality, excitation, chassis, indicators,
              curves, pts, peaks=None) -> PassResult:
    machine = recording.machine
    if machine is not None:
        settle_setting(r, recording, window, pts)
    op = _prepare(r, recording, window, quality, excitation, chassis, indicators)
    if window.incomplete:
        return r.done("incomplete", f"the log ends inside the pass (at t={window.t_end_s:.3f} s, "
                                    f"{recording.iso(window.t_end_s)})")
    if quality is not None and quality.bad_data:
        for key in ("a1_op_mm", "ax_op_mm", "aphi_op_rad", "isolation_pct"):
            r.row[key] = math.nan  # amplitudes of unusable data are no reading
        return r.done("bad_data", quality.reason or
                      "too much of the pass is unusable")
    if machine is None:
        return r.done("bad_data", "no machine parameters: the model cannot be fitted")
    if excitation is None or not np.any(excitation.vibrating):
        return r.done("not_identifiable", "vibration never on in this pass")
    arrays = _sample_arrays(recording, window, excitation)
    if arrays is None:
        return r.done("bad_data", "no drum accelerometer samples in the pass")
    omega_peak = peak_omega_rad_s(curves, peaks)
    r.row["omega_peak_rad_s"] = omega_peak
    return _fit_and_judge(r, recording, window, excitation, indicators, arrays, op, omega_peak)


def _segments(window, drum_only: bool):
    segs = [(n, s) for n, s in (("up", window.run_up), ("down", window.run_down))
            if s is not None]
    if drum_only:
        # without a pickup the speed is the drum's phase rate; on a run-down the
        # drum's ringing at its natural frequency outlasts the forced response
        # below resonance and the reading follows the ringing, not the shaft
        segs = [(n, s) for n, s in segs if n == "up"]
    return [s for _, s in segs], tuple(n for n, _ in segs)


def _fit_and_judge(r: _Row, recording, window, excitation, indicators, arrays, op,
                   omega_peak) -> PassResult:
    machine = r.machine
    t, acc, valid, theta, omega, domega = arrays
    drum_only = excitation is not None and bool(excitation.drum_referenced)
    segments, names = _segments(window, drum_only)
    k1_init = _k1_init(machine, omega_peak)
    w_min = RINGING_FRACTION * omega_n3(machine, k1_init) if k1_init is not None else 0.0
    contact = judge_contact(indicators, window.steady, segments,
                            None if indicators is None else excitation.omega_at(indicators.t_s),
                            w_min)
    r.row.update(liftoff_fraction=contact.steady_fraction,
                 liftoff_fraction_sweep=contact.sweep_fraction,
                 operating_mode=contact.mode)
    lost_msg = contact_message(contact, recording.iso) if contact.lost else None
    if contact.not_judged:
        r.warn(contact.not_judged)
    omega_max = float(np.max(excitation.omega_rad_s[excitation.vibrating]))
    r.row["omega_max_rad_s"] = omega_max
    if not segments:
        if lost_msg:
            return r.done("loss_of_contact", lost_msg)
        if drum_only and window.run_down is not None:
            return r.done("not_identifiable", "no speed pickup and no run-up in the pass: on "
                                              "a run-down the drum's own ringing hides the "
                                              "shaft speed")
        return r.done("not_identifiable", "no run-up or run-down in the pass: the sweep "
                                          "through the resonance is missing")
    if k1_init is not None and omega_max < MIN_CROSSING_RATIO * omega_n3(machine, k1_init):
        return r.done("loss_of_contact", lost_msg) if lost_msg else r.done(
            "not_identifiable", _not_crossed(r, machine, omega_max, omega_n3(machine, k1_init)))
    lag_std = float(excitation.pickup_lag_std_s)
    if not np.isfinite(lag_std) and not drum_only:
        # the tracker could not measure the pickup lag (a single short sweep
        # above resonance): the fit still corrects the time base, from the
        # run-up's and run-down's opposite shifts, under a broad prior
        lag_std = UNKNOWN_LAG_STD_S
    scale_std = scale_tolerance(machine)
    fit, unexplained = sweep_fit(r, (t, acc, valid, theta, omega, domega, segments, k1_init), {
        "lag_std_s": lag_std, "phase_from_drum": drum_only, "scale_std": scale_std,
        "omega_std_rad_s": np.interp(t, excitation.t_s, excitation.omega_std_rad_s),
        "segment_names": names})
    machine = r.machine
    if unexplained:
        return r.done("model_misfit", unexplained)
    if fit is None:
        return r.done("loss_of_contact", lost_msg) if lost_msg else r.done(
            "not_identifiable", "too few usable samples in the run-up and run-down")
    r.fit = fit
    fill_budget(r.row, fit)
    if not np.isfinite(fit.k1_n_per_m):
        verdict = judge_fit(fit, scale_std, 0.0, MIN_TIME_NEAR_RESONANCE_S)
        return r.done(verdict.status, verdict.message)
    if lost_msg:
        # the linear model does not hold: its k1 only as a flagged extra, and
        # the unilateral model's where it determines one
        r.row["k1_linear_n_per_m"] = fit.k1_n_per_m
        contact_k1(r, machine, arrays, indicators, fit, (contact, op))
        return r.done("loss_of_contact", lost_msg)
    return _status_after_fit(r, machine, fit, t, omega, segments, drum_only, op, omega_peak,
                             scale_std)


def _status_after_fit(r: _Row, machine, fit, t, omega, segments, drum_only, op, omega_peak,
                      scale_std) -> PassResult:
    k1, c1 = fit.k1_n_per_m, fit.c1_ns_per_m
    wn = natural_modes(machine, k1).omega_n_rad_s
    curve = fitted_curve(machine, k1, c1, fit.omega_max_rad_s)
    if float(r.row["omega_max_rad_s"]) < MIN_CROSSING_RATIO * wn[2]:
        return r.done("not_identifiable",
                      _not_crossed(r, machine, float(r.row["omega_max_rad_s"]), wn[2]))
    if drum_only and (not fit.converged or fit.budget.get("pass", 1.0)
                      > MAX_K1_REL_STD_DRUM_ONLY):
        return r.done("not_identifiable", (
            "no speed pickup in the pass: the excitation comes from the drum alone and k1 "
            f"is determined only to +-{100 * Z95 * fit.budget.get('pass', math.nan):.1f} %"))
    near = _time_near(t, omega, wn[2], segments)
    verdict = judge_fit(fit, scale_std, near, MIN_TIME_NEAR_RESONANCE_S)
    for w in verdict.warnings:
        r.warn(w)
    fill_ends(r.row, fit)
    if verdict.interval is not None:
        k, lo, hi = verdict.interval
        # the mass that vibrates with the drum only adds to m1 (model.priors)
        hi = widened_high(k, hi, machine)
        k, lo, hi = under_law(r.row, machine, fit, (k, lo, hi), _op_omega(op, fit))
        r.row.update(k1_n_per_m=k, k1_low_n_per_m=lo, k1_high_n_per_m=hi,
                     k1_evidence="sweep" if verdict.status == "ok" else "")
    if verdict.status not in ("ok", "model_misfit") or verdict.interval is None:
        return r.done(verdict.status, verdict.message)
    r.row.update(c1_ns_per_m=c1_at_op(fit, r.row, _op_omega(op, fit)), omega_n1_rad_s=wn[0],
                 omega_n2_rad_s=wn[1], omega_n3_rad_s=wn[2])
    if op is not None:
        r.row["contact_force_amplitude_n"] = contact_force_amplitude_n(
            machine, k1, c1, op.omega_op_rad_s, op.a1_op_m)
    if np.isfinite(omega_peak):
        # the 1-DOF reading only where the 3-DOF one stands beside it
        r.row["k1_sdof_n_per_m"] = k1_sdof_n_per_m(machine, omega_peak)
    if op is not None and np.isfinite(op.omega_op_rad_s):
        w = liftoff_warning(machine, k1, c1, op.omega_op_rad_s)
        if w:
            r.warn(w)
        r.row.update(operating_advice(machine, k1, c1, op, lifting=bool(w)))
    return r.done(verdict.status, verdict.message, curve)


def _op_omega(op, fit) -> float:
    """The operating speed (rad/s): the steady part's, else the sweep's top."""
    w = op.omega_op_rad_s if op is not None else math.nan
    return float(w) if np.isfinite(w) else float(fit.omega_max_rad_s)


def _not_crossed(r: _Row, machine, omega_max: float, wn3: float) -> str:
    """The message of a sweep that stayed below the resonance; the row gets the
    lower bound it still gives (``k1_stiffer_than_n_per_m``): a resonance the
    sweep would have crossed with margin lies below ``omega_max / 1.2``, so
    the soil is at least as stiff as the ``k1`` that puts ``omega_n3`` there."""
    try:
        r.row["k1_stiffer_than_n_per_m"] = k1_for_omega_n3(machine,
                                                           omega_max / MIN_CROSSING_RATIO)
    except ValueError:  # below the drum's resonance on no soil at all: no bound
        r.row["k1_stiffer_than_n_per_m"] = math.nan
    return (f"the sweep reached {omega_max:.1f} rad/s, below {MIN_CROSSING_RATIO} x omega_n3 "
            f"= {MIN_CROSSING_RATIO * wn3:.1f} rad/s: the resonance was not crossed with margin")

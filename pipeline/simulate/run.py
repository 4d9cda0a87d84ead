"""Simulate one log: a compaction run of passes, seen through the sensors.

:func:`simulate_run` lays the passes on a time axis, integrates the roller's
response pass by pass (each pass on its own soil, the state carried across the
idle between them), samples the sensors and returns a
:class:`pipeline.recording.Recording` plus the ground truth as a plain dict
(:mod:`pipeline.io.truth` writes it as ``<stem>.truth.json``).
"""

from __future__ import annotations

import math

import numpy as np

from ..model import Machine, natural_modes
from ..recording import PassMarker, Recording, SpeedSeries
from .dynamics import SegmentResponse, linear_segment, unilateral_segment, varying_linear_segment
from .profiles import (
    PassSpec,
    build_profile,
    eccentric_force_n,
    soil_damping_ns_per_m,
    speed,
    theta_on_grid,
)
from .sensors import SensorSpec, accel_channels, phase_pulses, pickup_samples
from .soil import describe_factor

#: Operating speed over omega_n3 that counts as a clear crossing of the resonance.
CROSSING_MARGIN = 1.2
#: Largest omega h of the internal grid of the linear solution: the hold's
#: amplitude error is about (omega h)^4 / 100, so 0.15 keeps it below 1e-5.
MAX_OMEGA_H = 0.15
TRUTH_VERSION = 2
#: Longest stretch of constant soil when k1 varies along a pass (s). The drum-soil
#: mode's envelope time constant 1 / (zeta omega_n3) is 25-100 ms on rollers
#: (zeta 0.1-0.2, omega_n3 80-200 rad/s), so the response smooths a 10 ms
#: staircase into the continuous profile; at 6 km/h it is 1.7 cm of travel,
#: far below the drum's contact length that averages the real soil anyway.
SOIL_PIECE_S = 0.01
#: Spacing of the along-pass soil truth, ``k1_track`` (s).
K1_TRACK_STEP_S = 0.05
#: Spacing of the true shaft angle in the truth of a log with the phase pulse (s).
THETA_TRUTH_STEP_S = 0.01


def _oversample(omega_max_rad_s: float, rate_hz: float) -> int:
    return max(1, math.ceil(omega_max_rad_s / rate_hz / MAX_OMEGA_H))


def _boundaries(profile, n_out: int, rate_hz: float) -> list[int]:
    """Output-sample indices where the soil changes: mid-idle between passes."""
    cuts = [0]
    for a, b in zip(profile.passes[:-1], profile.passes[1:], strict=True):
        mid = 0.5 * (a.run_down_end_s + b.run_up_start_s)
        cuts.append(int(round(mid * rate_hz)))
    cuts.append(n_out - 1)
    return cuts


def simulate_run(
    machine: Machine,
    passes: list[PassSpec],
    sensors: SensorSpec,
    seed: int,
    t0_ns: int,
    *,
    contact: str = "bilateral",
    static_load_n: float | None = None,
    tail_idle_s: float = 2.0,
    marker_margin_s: float = 0.5,
    rk4_substeps: int = 20,
    source: str = "",
) -> tuple[Recording, dict]:
    """Simulate a log of ``passes`` and return it with its ground truth.

    Parameters
    ----------
    machine : Machine
        The roller (its ``c2``, ``c3`` damp the chassis modes).
    passes : list of PassSpec
        In time order.
    sensors : SensorSpec
    seed : int
        Seed of the one ``numpy.random.Generator(PCG64(seed))`` drawing every
        random number, so the output is bit-for-bit reproducible.
    t0_ns : int
        Epoch time of the first sample (ns).
    contact : {"bilateral", "unilateral"}
        Linear soil (the paper's model) or soil that only pushes (lift-off).
    static_load_n : float, optional
        Static drum load ``W`` (N); default ``machine.static_drum_load_n``.
    tail_idle_s : float
        Idle after the last pass (s).
    marker_margin_s : float
        Pass markers lie this far before the run-up and after the run-down (s).
    rk4_substeps : int
        RK4 steps per output sample in the unilateral case.
    source : str
        File name for the recording's messages.

    Returns
    -------
    recording : Recording
    truth : dict
        Per pass the window, soil, model modes, operating speed, crossing of
        ``omega_n3``, lift-off and expected status; plus sensors and seed.
    """
    if contact not in ("bilateral", "unilateral"):
        raise ValueError(f"contact = {contact!r}: expected 'bilateral' or 'unilateral'")
    rng = np.random.Generator(np.random.PCG64(seed))
    profile = build_profile(passes, tail_idle_s, rng)
    rate = float(sensors.accel_rate_hz)
    n_out = int(np.floor(profile.duration_s * rate)) + 1
    w_load = machine.static_drum_load_n if static_load_n is None else float(static_load_n)
    omega_max = max(p.omega_op_rad_s * (1.0 + p.wander_frac) for p in passes)
    sub = _oversample(omega_max, rate) if contact == "bilateral" else 2 * rk4_substeps
    # the simulation grid: `sub` points per output sample (RK4 needs the force
    # at half steps, so there it is twice the RK4 steps)
    dt_f = 1.0 / (rate * sub)
    t_f = np.arange((n_out - 1) * sub + 1) * dt_f
    omega_f, domega_f = speed(profile, t_f)
    theta_f = theta_on_grid(omega_f, dt_f)
    force_f = eccentric_force_n(machine.m0r_kgm, omega_f, domega_f, theta_f)
    pulses_true = (phase_pulses(theta_f, dt_f, machine.phase_ref_rad)
                   if sensors.phase_pulse else None)
    theta_truth = _theta_truth(theta_f, omega_f, dt_f, n_out / rate) if sensors.phase_pulse \
        else None
    del omega_f, domega_f, theta_f

    cuts = _boundaries(profile, n_out, rate)
    z = None
    segs: list[SegmentResponse] = []
    soils = []
    for i, spec in enumerate(passes):
        c1 = soil_damping_ns_per_m(spec.k1_n_per_m, spec.zeta, machine.m1_kg)
        soils.append(c1)
        f_seg = force_f[cuts[i] * sub: cuts[i + 1] * sub + 1]
        if spec.k1_factor is not None:
            seg = _varying_soil_segment(machine, spec, profile.passes[i], f_seg, cuts[i],
                                        cuts[i + 1], rate, sub, dt_f, z, w_load, contact,
                                        rk4_substeps)
        elif contact == "bilateral":
            seg = linear_segment(machine, spec.k1_n_per_m, c1, f_seg, dt_f, z, w_load,
                                 decimate=sub)
        else:
            seg = unilateral_segment(machine, spec.k1_n_per_m, c1, f_seg, 2 * dt_f,
                                     rk4_substeps, z, w_load)
        z = seg.state_end
        segs.append(seg)
    last = len(segs) - 1
    accel = np.concatenate([s.point_accel_mps2[:-1] if k < last else s.point_accel_mps2
                            for k, s in enumerate(segs)])
    contact_n = np.concatenate([s.contact_force_n[:-1] if k < last else s.contact_force_n
                                for k, s in enumerate(segs)])
    channels, clipped = accel_channels(sensors, accel, rng)
    t_sp, rpm = pickup_samples(sensors, n_out / rate,
                               lambda t: speed(profile, t)[0], rng)
    pulses_logged = None
    if pulses_true is not None:
        # drawn last, so a log with the pulse has the same noise as one without
        pulses_logged = (pulses_true + machine.phase_pulse_delay_s
                         + sensors.phase_pulse_jitter_s * rng.standard_normal(pulses_true.size))
        pulses_logged = pulses_logged[(pulses_logged >= 0.0) & (pulses_logged < n_out / rate)]
    markers = []
    for k, p in enumerate(profile.passes, start=1):
        markers.append(PassMarker(p.run_up_start_s - marker_margin_s, k, "start"))
        markers.append(PassMarker(p.run_down_end_s + marker_margin_s, k, "end"))
    rec = Recording(
        source=source, path="", sha256="", format="mcap", t0_ns=int(t0_ns), machine=machine,
        machine_source="simulator", channels=channels, speed=SpeedSeries(t_sp, rpm),
        pass_markers=markers,
        sensors={name: ch.sensor for name, ch in channels.items()},
        phase_pulse_t_s=pulses_logged,
    )
    truth = _truth(machine, passes, profile, segs, soils, cuts, contact_n, rate, contact,
                   w_load, marker_margin_s, sensors, seed, t0_ns, n_out, clipped, sub)
    if pulses_true is not None:
        truth["phase_pulse"] = {
            "phase_ref_rad": machine.phase_ref_rad,
            "delay_s": machine.phase_pulse_delay_s,
            "jitter_s": sensors.phase_pulse_jitter_s,
            "true_t_s": pulses_true.tolist(),
            "logged_t_s": pulses_logged.tolist(),
            **theta_truth,
        }
    return rec, truth


def _theta_truth(theta_f: np.ndarray, omega_f: np.ndarray, dt_f: float,
                 duration_s: float) -> dict:
    """The true shaft angle and speed every :data:`THETA_TRUTH_STEP_S` (plain lists).

    ``theta`` is the force's angle: ``F = m0r (omega^2 sin theta - domega/dt cos theta)``.
    """
    t = np.arange(0.0, duration_s, THETA_TRUTH_STEP_S)
    grid = np.arange(theta_f.size) * dt_f
    return {"theta_t_s": t.tolist(), "theta_rad": np.interp(t, grid, theta_f).tolist(),
            "omega_rad_s": np.interp(t, grid, omega_f).tolist()}


def soil_along_pass(spec: PassSpec, run_up_start_s: float, t_s: np.ndarray,
                    m1_kg: float) -> tuple[np.ndarray, np.ndarray]:
    """``k1(t)`` (N/m) and ``c1(t) = 2 zeta sqrt(k1(t) m1)`` (N s/m) of a pass.

    Parameters
    ----------
    spec : PassSpec
    run_up_start_s : float
        The pass's run-up start on the log's time axis (s).
    t_s : ndarray
        Times on the log's time axis (s).
    m1_kg : float
        Drum mass (kg).
    """
    t = np.asarray(t_s, dtype=float)
    if spec.k1_factor is None:
        factor = np.ones_like(t)
    else:
        factor = np.asarray(spec.k1_factor(t - run_up_start_s), dtype=float)
        bad = ~(np.isfinite(factor) & (factor > 0))
        if factor.shape != t.shape or bad.any():
            where = (f"at t = {t[np.argmax(bad)]:.3f} s" if factor.shape == t.shape
                     else f"shape {factor.shape} for {t.shape} times")
            raise ValueError(f"PassSpec.k1_factor must give finite factors > 0 for an "
                             f"array of times: {where}")
    k1 = spec.k1_n_per_m * factor
    return k1, 2.0 * spec.zeta * np.sqrt(k1 * m1_kg)


def _varying_soil_segment(machine, spec, timing, f_seg, i0, i1, rate, sub, dt_f, z, w_load,
                          contact, rk4_substeps) -> SegmentResponse:
    """One pass's segment (output samples ``i0`` to ``i1``) on soil varying along it.

    Bilateral: the soil is held over pieces of :data:`SOIL_PIECE_S` at its value
    at each piece's middle. Unilateral: RK4 holds it over each output interval.
    """
    n_int = i1 - i0
    if contact == "bilateral":
        piece = round(_held_s(rate, contact) * rate)
        starts = np.arange(0, n_int, piece)
        mids = i0 + 0.5 * (starts + np.minimum(starts + piece, n_int))
        k1, c1 = soil_along_pass(spec, timing.run_up_start_s, mids / rate, machine.m1_kg)
        return varying_linear_segment(machine, k1, c1, piece, f_seg, dt_f, z, w_load,
                                      decimate=sub)
    mids = i0 + np.arange(n_int) + 0.5
    k1, c1 = soil_along_pass(spec, timing.run_up_start_s, mids / rate, machine.m1_kg)
    return unilateral_segment(machine, k1, c1, f_seg, 2 * dt_f, rk4_substeps, z, w_load)


def _k1_track(spec: PassSpec, timing, t_start_s: float, t_end_s: float, m1_kg: float,
              held_s: float) -> dict:
    """The soil under the drum every :data:`K1_TRACK_STEP_S` over a pass's window."""
    n = int(np.floor((t_end_s - t_start_s) / K1_TRACK_STEP_S + 1e-9)) + 1
    t = t_start_s + K1_TRACK_STEP_S * np.arange(n)
    k1, c1 = soil_along_pass(spec, timing.run_up_start_s, t, m1_kg)
    # plain lists, so truth dicts compare with == like the rest of the truth
    return {
        "t_s": t.tolist(),
        "k1_n_per_m": k1.tolist(),
        "c1_ns_per_m": c1.tolist(),
        "x_m": (spec.travel_speed_m_s * (t - timing.run_up_start_s)).tolist(),
        "step_s": K1_TRACK_STEP_S,
        "travel_speed_m_s": spec.travel_speed_m_s,
        "factor": describe_factor(spec.k1_factor),
        # how long the simulation held the soil constant (None: homogeneous)
        "held_s": None if spec.k1_factor is None else held_s,
    }


def _held_s(rate_hz: float, contact: str) -> float:
    """Time over which the simulation holds varying soil constant (s)."""
    if contact == "bilateral":
        return max(1, int(np.floor(SOIL_PIECE_S * rate_hz + 1e-9))) / rate_hz
    return 1.0 / rate_hz


def _status(crossed: bool, lifts_off: bool) -> str:
    if lifts_off:
        return "loss_of_contact"
    return "ok" if crossed else "not_identifiable"


def _truth(machine, passes, profile, segs, soils, cuts, contact_n, rate, contact, w_load,
           margin, sensors, seed, t0_ns, n_out, clipped, sub) -> dict:
    out_passes = []
    for k, (spec, p, seg, c1) in enumerate(zip(passes, profile.passes, segs, soils,
                                               strict=True)):
        modes = natural_modes(machine, spec.k1_n_per_m).omega_n_rad_s
        crossed = spec.omega_op_rad_s >= CROSSING_MARGIN * modes[2]
        i0 = max(int(np.floor((p.run_up_start_s - margin) * rate)), 0)
        i1 = min(int(np.ceil((p.run_down_end_s + margin) * rate)) + 1, n_out)
        f_min = float(contact_n[i0:i1].min())
        s0 = int(np.ceil(p.steady_start_s * rate))
        s1 = int(np.ceil(p.run_down_start_s * rate))
        air = float(np.mean(contact_n[s0:s1] <= 0.0)) if contact == "unilateral" else 0.0
        lifts = contact == "unilateral" and seg.lifted_s > 0.0
        first = None
        if lifts and seg.first_lift_off_s is not None:
            first = cuts[k] / rate + seg.first_lift_off_s
        out_passes.append({
            "index": k + 1,
            "t_start_s": p.run_up_start_s - margin,
            "t_end_s": p.run_down_end_s + margin,
            "vibration_s": [p.run_up_start_s, p.run_down_end_s],
            "run_up_s": [p.run_up_start_s, p.steady_start_s],
            "steady_s": [p.steady_start_s, p.run_down_start_s],
            "run_down_s": [p.run_down_start_s, p.run_down_end_s],
            "k1_n_per_m": spec.k1_n_per_m,
            "c1_ns_per_m": c1,
            "zeta": spec.zeta,
            "omega_n1_rad_s": float(modes[0]),
            "omega_n2_rad_s": float(modes[1]),
            "omega_n3_rad_s": float(modes[2]),
            "omega_op_rad_s": spec.omega_op_rad_s,
            "omega_op_over_omega_n3": spec.omega_op_rad_s / float(modes[2]),
            "speed_wander_frac": spec.wander_frac,
            "crossed_omega_n3": bool(crossed),
            "lifts_off": bool(lifts),
            "first_lift_off_s": first,
            "lifted_time_s": seg.lifted_s if contact == "unilateral" else 0.0,
            "contact_force_min_n": f_min,
            "steady_air_fraction": air,
            "expected_status": _status(bool(crossed), bool(lifts)),
            "k1_track": _k1_track(spec, p, p.run_up_start_s - margin,
                                  p.run_down_end_s + margin, machine.m1_kg,
                                  _held_s(rate, contact)),
        })
    return {
        "truth_version": TRUTH_VERSION,
        "seed": int(seed),
        "t0_ns": int(t0_ns),
        "duration_s": n_out / rate,
        "contact": contact,
        "linear_contact": contact == "bilateral",
        "static_drum_load_n": w_load,
        "crossing_margin": CROSSING_MARGIN,
        "internal_steps_per_sample": sub if contact == "bilateral" else sub // 2,
        "integrator": ("modal first-order hold, 4th-order smooth-force correction"
                       if contact == "bilateral" else "classical RK4"),
        "machine": machine.to_mapping(),
        "sensors": sensors.as_dict(),
        "clipped_samples": clipped,
        "pass_count": len(out_passes),
        "passes": out_passes,
    }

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

from ..model import Machine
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
from .soil import soil_along_pass
from .truth import marker_span, run_truth, theta_truth

#: Largest omega h of the internal grid of the linear solution: the hold's
#: amplitude error is about (omega h)^4 / 100, so 0.15 keeps it below 1e-5.
MAX_OMEGA_H = 0.15
#: Longest stretch of constant soil when k1 varies along a pass (s). The drum-soil
#: mode's envelope time constant 1 / (zeta omega_n3) is 25-100 ms on rollers
#: (zeta 0.1-0.2, omega_n3 80-200 rad/s), so the response smooths a 10 ms
#: staircase into the continuous profile; at 6 km/h it is 1.7 cm of travel,
#: far below the drum's contact length that averages the real soil anyway.
SOIL_PIECE_S = 0.01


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
    force_f, pulses_true, theta_true = _forcing(machine, sensors, profile, n_out, rate, sub,
                                                dt_f)

    cuts = _boundaries(profile, n_out, rate)
    segs, soils = _respond(machine, passes, profile, force_f, cuts, rate, sub, dt_f, w_load,
                           contact, rk4_substeps)
    accel, contact_n = _joined_segments(segs)
    channels, clipped = accel_channels(sensors, accel, rng)
    t_sp, rpm = pickup_samples(sensors, n_out / rate,
                               lambda t: speed(profile, t)[0], rng)
    # drawn last, so a log with the pulse has the same noise as one without
    pulses_true, pulses_logged = _logged_pulses(pulses_true, machine, sensors, n_out / rate,
                                                rng)
    markers = _pass_markers(passes, profile, marker_margin_s)
    rec = Recording(
        source=source, path="", sha256="", format="mcap", t0_ns=int(t0_ns), machine=machine,
        machine_source="simulator", channels=channels, speed=SpeedSeries(t_sp, rpm),
        pass_markers=markers,
        sensors={name: ch.sensor for name, ch in channels.items()},
        phase_pulse_t_s=pulses_logged,
    )
    ctx = {"rate": rate, "contact": contact, "margin": marker_margin_s, "n_out": n_out,
           "contact_n": contact_n, "cuts": cuts, "held_s": held_s(rate, contact),
           "pulse": sensors.phase_pulse}
    truth = run_truth(machine, passes, profile, segs, soils, ctx, sensors, seed, t0_ns,
                      clipped, sub, w_load)
    if pulses_true is not None:
        truth["phase_pulse"] = {
            "phase_ref_rad": machine.phase_ref_rad,
            "delay_s": machine.phase_pulse_delay_s,
            "jitter_s": sensors.phase_pulse_jitter_s,
            "true_t_s": pulses_true.tolist(),
            "logged_t_s": pulses_logged.tolist(),
            **theta_true,
        }
    return rec, truth


def _forcing(machine: Machine, sensors: SensorSpec, profile, n_out: int, rate: float,
             sub: int, dt_f: float) -> tuple[np.ndarray, np.ndarray | None, dict | None]:
    """The eccentric's force (N) on the simulation grid (``sub`` points of
    ``dt_f`` s per output sample at ``rate`` Hz), and, with a phase pulse
    sensor, the true pulse instants (s) and the eccentric angle's truth."""
    t_f = np.arange((n_out - 1) * sub + 1) * dt_f
    omega_f, domega_f = speed(profile, t_f)
    theta_f = theta_on_grid(omega_f, dt_f)
    force_f = eccentric_force_n(machine.m0r_kgm, omega_f, domega_f, theta_f)
    pulses_true = (phase_pulses(theta_f, dt_f, machine.phase_ref_rad)
                   if sensors.phase_pulse else None)
    theta_true = (theta_truth(theta_f, omega_f, dt_f, n_out / rate) if sensors.phase_pulse
                  else None)
    return force_f, pulses_true, theta_true


def _joined_segments(segs) -> tuple[np.ndarray, np.ndarray]:
    """The segments' point accelerations (m/s^2) and contact force (N) end to end
    (each segment's last sample is the next one's first)."""
    last = len(segs) - 1
    accel = np.concatenate([s.point_accel_mps2[:-1] if k < last else s.point_accel_mps2
                            for k, s in enumerate(segs)])
    contact_n = np.concatenate([s.contact_force_n[:-1] if k < last else s.contact_force_n
                                for k, s in enumerate(segs)])
    return accel, contact_n


def _pass_markers(passes: list[PassSpec], profile, margin_s: float) -> list[PassMarker]:
    """A start and an end marker per pass, ``margin_s`` outside its run-up and run-down."""
    markers = []
    for k, (spec, p) in enumerate(zip(passes, profile.passes, strict=True), start=1):
        t_start, t_end = marker_span(spec, p, margin_s)
        markers.append(PassMarker(t_start, k, "start"))
        markers.append(PassMarker(t_end, k, "end"))
    return markers


def _respond(machine, passes, profile, force_f, cuts, rate, sub, dt_f, w_load, contact,
             rk4_substeps) -> tuple[list[SegmentResponse], list[float]]:
    """The response pass by pass, each on its soil, the state carried across;
    and each pass's nominal ``c1`` (N s/m)."""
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
    return segs, soils


def _varying_soil_segment(machine, spec, timing, f_seg, i0, i1, rate, sub, dt_f, z, w_load,
                          contact, rk4_substeps) -> SegmentResponse:
    """One pass's segment (output samples ``i0`` to ``i1``) on soil varying along it.

    Bilateral: the soil is held over pieces of :data:`SOIL_PIECE_S` at its value
    at each piece's middle. Unilateral: RK4 holds it over each output interval.
    """
    n_int = i1 - i0
    if contact == "bilateral":
        piece = round(held_s(rate, contact) * rate)
        starts = np.arange(0, n_int, piece)
        mids = i0 + 0.5 * (starts + np.minimum(starts + piece, n_int))
        k1, c1 = soil_along_pass(spec, timing.run_up_start_s, mids / rate, machine.m1_kg)
        return varying_linear_segment(machine, k1, c1, piece, f_seg, dt_f, z, w_load,
                                      decimate=sub)
    mids = i0 + np.arange(n_int) + 0.5
    k1, c1 = soil_along_pass(spec, timing.run_up_start_s, mids / rate, machine.m1_kg)
    return unilateral_segment(machine, k1, c1, f_seg, 2 * dt_f, rk4_substeps, z, w_load)


def held_s(rate_hz: float, contact: str) -> float:
    """Time over which the simulation holds varying soil constant (s)."""
    if contact == "bilateral":
        return max(1, int(np.floor(SOIL_PIECE_S * rate_hz + 1e-9))) / rate_hz
    return 1.0 / rate_hz


def _logged_pulses(true_t_s, machine: Machine, sensors: SensorSpec, duration_s: float,
                   rng: np.random.Generator) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The pulses as the logger stamps them: late by the machine's delay, with the
    sensors' jitter; those stamped within the log kept, with their true instants."""
    if true_t_s is None:
        return None, None
    logged = (true_t_s + machine.phase_pulse_delay_s
              + sensors.phase_pulse_jitter_s * rng.standard_normal(true_t_s.size))
    inside = (logged >= 0.0) & (logged < duration_s)
    return true_t_s[inside], logged[inside]

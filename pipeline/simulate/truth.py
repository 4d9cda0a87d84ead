"""The ground truth of a simulated log, as a plain dict.

Per pass: its window (the pass markers' span), the parts of its speed profile
inside it, the soil (nominal and along the pass, ``k1_track``), the model's
modes, the crossing of ``omega_n3`` and the soil met there, lift-off, and the
status and evidence the contract expects of an analysis; for a log with the
phase pulse, the pulse instants and the true shaft angle.
"""

from __future__ import annotations

import numpy as np

from ..model import Machine, natural_modes
from .profiles import PassSpec, PassTiming, RunProfile, speed
from .soil import describe_factor, soil_along_pass

TRUTH_VERSION = 2
#: Operating speed over omega_n3 that counts as a clear crossing of the resonance.
CROSSING_MARGIN = 1.2
#: Spacing of the along-pass soil truth, ``k1_track`` (s).
K1_TRACK_STEP_S = 0.05
#: Spacing of the true shaft angle in the truth of a log with the phase pulse (s).
THETA_TRUTH_STEP_S = 0.01
#: Relative difference of k1 between the run-up's and the run-down's crossing
#: beyond which the one-k1 model cannot fit the pass: ``model_misfit``.
CROSSINGS_DISAGREE = 0.05
#: Time step of the search for the crossings (s).
CROSSING_STEP_S = 0.005


def marker_span(spec: PassSpec, p: PassTiming, margin_s: float) -> tuple[float, float]:
    """Where the pass markers lie (s): around the vibration, or inside the steady
    part when the pass is marked ``steady`` (neither run-up nor run-down in it)."""
    if spec.marked_span == "steady":
        return p.steady_start_s + margin_s, p.run_down_start_s - margin_s
    return p.run_up_start_s - margin_s, p.run_down_end_s + margin_s


def theta_truth(theta_f: np.ndarray, omega_f: np.ndarray, dt_f: float,
                duration_s: float) -> dict:
    """The true shaft angle and speed every :data:`THETA_TRUTH_STEP_S` (plain lists).

    ``theta`` is the force's angle: ``F = m0r (omega^2 sin theta - domega/dt cos theta)``.
    """
    t = np.arange(0.0, duration_s, THETA_TRUTH_STEP_S)
    grid = np.arange(theta_f.size) * dt_f
    return {"theta_t_s": t.tolist(), "theta_rad": np.interp(t, grid, theta_f).tolist(),
            "omega_rad_s": np.interp(t, grid, omega_f).tolist()}


def k1_track(spec: PassSpec, p: PassTiming, t_start_s: float, t_end_s: float, m1_kg: float,
             held_s: float) -> dict:
    """The soil under the drum every :data:`K1_TRACK_STEP_S` over a pass's window.

    ``x_m`` is the distance travelled from the run-up start; ``held_s`` how long
    the simulation held varying soil constant (None for homogeneous soil).
    """
    n = int(np.floor((t_end_s - t_start_s) / K1_TRACK_STEP_S + 1e-9)) + 1
    t = t_start_s + K1_TRACK_STEP_S * np.arange(n)
    k1, c1 = soil_along_pass(spec, p.run_up_start_s, t, m1_kg)
    # plain lists, so truth dicts compare with == like the rest of the truth
    return {
        "t_s": t.tolist(),
        "k1_n_per_m": k1.tolist(),
        "c1_ns_per_m": c1.tolist(),
        "x_m": (spec.travel_speed_m_s * (t - p.run_up_start_s)).tolist(),
        "step_s": K1_TRACK_STEP_S,
        "travel_speed_m_s": spec.travel_speed_m_s,
        "factor": describe_factor(spec.k1_factor),
        "held_s": None if spec.k1_factor is None else held_s,
    }


def crossing_k1(machine: Machine, spec: PassSpec, p: PassTiming,
                profile: RunProfile) -> list[float | None]:
    """``k1`` (N/m) where the run-up and the run-down cross ``omega_n3`` of the soil
    under the drum at that instant; None for a side that never crosses."""
    if spec.k1_factor is None:
        crossed = spec.omega_op_rad_s >= natural_modes(machine, spec.k1_n_per_m).omega_n3_rad_s
        return [spec.k1_n_per_m if crossed else None] * 2
    out: list[float | None] = []
    for a, b in ((p.run_up_start_s, p.steady_start_s), (p.run_down_start_s, p.run_down_end_s)):
        t = np.arange(a, b, CROSSING_STEP_S)
        omega = speed(profile, t)[0]
        k1, _ = soil_along_pass(spec, p.run_up_start_s, t, machine.m1_kg)
        w3 = np.array([natural_modes(machine, float(k)).omega_n3_rad_s for k in k1])
        above = omega >= w3
        change = np.flatnonzero(above[1:] != above[:-1])
        out.append(float(k1[change[0] + 1]) if change.size else None)
    return out


def expected(spec: PassSpec, crossed: bool, lifts: bool, k1_cross: list,
             pulse: bool) -> tuple[str, str | None]:
    """The status and ``k1_evidence`` the contract expects of the pass."""
    if lifts:
        return "loss_of_contact", None
    if spec.marked_span == "steady":
        # no sweep inside the pass: the pulse gives the force's phase, the file's
        # other passes the amplitude scale
        return ("ok", "pulse") if pulse else ("not_identifiable", None)
    if not crossed:
        return "not_identifiable", None
    up, down = k1_cross
    if up is not None and down is not None and abs(down / up - 1) > CROSSINGS_DISAGREE:
        return "model_misfit", None
    return "ok", "sweep"


def _pass_truth(k: int, machine: Machine, spec: PassSpec, p: PassTiming, seg, c1: float,
                ctx: dict) -> dict:
    """One pass's truth (``ctx``: the run's rate, contact, margin, contact force,
    first output sample of each segment, hold time and whether it logs pulses)."""
    rate, contact, margin = ctx["rate"], ctx["contact"], ctx["margin"]
    modes = natural_modes(machine, spec.k1_n_per_m).omega_n_rad_s
    crossed = spec.omega_op_rad_s >= CROSSING_MARGIN * modes[2]
    t_start, t_end = marker_span(spec, p, margin)
    i0 = max(int(np.floor(t_start * rate)), 0)
    i1 = min(int(np.ceil(t_end * rate)) + 1, ctx["n_out"])
    contact_n = ctx["contact_n"]
    s0 = int(np.ceil(p.steady_start_s * rate))
    s1 = int(np.ceil(p.run_down_start_s * rate))
    air = float(np.mean(contact_n[s0:s1] <= 0.0)) if contact == "unilateral" else 0.0
    lifts = contact == "unilateral" and seg.lifted_s > 0.0
    first = None
    if lifts and seg.first_lift_off_s is not None:
        first = ctx["cuts"][k] / rate + seg.first_lift_off_s
    k1_cross = crossing_k1(machine, spec, p, ctx["profile"])
    status, evidence = expected(spec, bool(crossed), bool(lifts), k1_cross, ctx["pulse"])
    whole = spec.marked_span != "steady"
    return {
        "index": k + 1,
        "t_start_s": t_start,
        "t_end_s": t_end,
        "vibration_s": [p.run_up_start_s, p.run_down_end_s],
        "run_up_s": [p.run_up_start_s, p.steady_start_s] if whole else None,
        "steady_s": [p.steady_start_s, p.run_down_start_s] if whole else [t_start, t_end],
        "run_down_s": [p.run_down_start_s, p.run_down_end_s] if whole else None,
        "marked_span": spec.marked_span,
        # the speed profile's parts whatever the markers say (a pass marked
        # steady has them outside its window)
        "profile_s": {"run_up_s": [p.run_up_start_s, p.steady_start_s],
                      "steady_s": [p.steady_start_s, p.run_down_start_s],
                      "run_down_s": [p.run_down_start_s, p.run_down_end_s]},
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
        "k1_at_crossings_n_per_m": k1_cross,
        "lifts_off": bool(lifts),
        "first_lift_off_s": first,
        "lifted_time_s": seg.lifted_s if contact == "unilateral" else 0.0,
        "contact_force_min_n": float(contact_n[i0:i1].min()),
        "steady_air_fraction": air,
        "expected_status": status,
        "k1_evidence": evidence,
        "k1_track": k1_track(spec, p, t_start, t_end, machine.m1_kg, ctx["held_s"]),
    }


def run_truth(machine: Machine, passes: list[PassSpec], profile: RunProfile, segs: list,
              soils: list[float], ctx: dict, sensors, seed: int, t0_ns: int, clipped: dict,
              sub: int, w_load: float) -> dict:
    """The whole log's truth (see :func:`_pass_truth` for ``ctx``)."""
    contact = ctx["contact"]
    out_passes = [_pass_truth(k, machine, spec, p, seg, c1, {**ctx, "profile": profile})
                  for k, (spec, p, seg, c1) in enumerate(zip(passes, profile.passes, segs,
                                                             soils, strict=True))]
    return {
        "truth_version": TRUTH_VERSION,
        "seed": int(seed),
        "t0_ns": int(t0_ns),
        "duration_s": ctx["n_out"] / ctx["rate"],
        "contact": contact,
        "linear_contact": contact == "bilateral",
        "static_drum_load_n": w_load,
        "crossing_margin": CROSSING_MARGIN,
        "marker_margin_s": ctx["margin"],
        "internal_steps_per_sample": sub if contact == "bilateral" else sub // 2,
        "integrator": ("modal first-order hold, 4th-order smooth-force correction"
                       if contact == "bilateral" else "classical RK4"),
        "machine": machine.to_mapping(),
        "sensors": sensors.as_dict(),
        "clipped_samples": clipped,
        "pass_count": len(out_passes),
        "passes": out_passes,
    }

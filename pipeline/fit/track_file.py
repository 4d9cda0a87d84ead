"""Stiffness tracks of the passes without a sweep fit of their own: ``c1`` and
the amplitude scale from the file's other passes, declared, or a prior.

The scale (drum gain and ``m0r`` against the machine file) belongs to the
machine and its sensors, so the passes of one file share it: its median over
the file's ``ok`` passes, with the larger of their own uncertainty and their
spread. The soil's damping ratio changes less than its stiffness: ``c1`` of a
pass without a sweep is ``2 zeta sqrt(k1 m1)`` at the file's median ``zeta``
and the pass's own track, with the spread of ``zeta`` (at least
:data:`ZETA_LOG_SD_MIN`) as its uncertainty.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pipeline.model.priors import pulse_latency_floor
from pipeline.model.tolerances import scale_tolerance

from .law_pass import with_pulse_law
from .pulse_delay import pass_delay, recording_delay
from .track import TrackBasis, track_k1
from .track_pass import attach_track

#: Prior of the soil's damping ratio without any sweep in the file, and its
#: log standard deviation (compacted granular soils: 0.1 to 0.4).
ZETA_PRIOR, ZETA_PRIOR_LOG_SD = 0.2, 0.5
#: Least log standard deviation of a ``zeta`` carried from other passes: the
#: soil's damping ratio changes from pass to pass (0.1 to 0.3 within one file
#: of the robustness batch), so as wide as the prior.
ZETA_LOG_SD_MIN = 0.5
#: Least log standard deviation of ``c1`` from the pass's own sweep fit where
#: the model did not reproduce that sweep (soil varying, lift-off): on the
#: robustness batch such fits still found ``zeta`` within 10 % or so.
OWN_C1_LOG_SD_MIN = 0.25


def _declared_scale(machine) -> bool:
    declared = {k for k, _ in machine.tolerances}
    return {"drum_gain_tol", "m0r_kgm_tol"} <= declared


def file_basis(results, machine) -> tuple[float, float, float, float, str, dict] | None:
    """``(scale, var log scale, zeta, var log zeta, source, machine_shift)`` for
    the file's passes without a sweep; None without any basis at all."""
    bases = [(r.track_basis, r.row) for r in results
             if r.status == "ok" and getattr(r.track_basis, "source", "") == "sweep"]
    scale_sd = scale_tolerance(machine)
    if not bases:
        source = "declared" if _declared_scale(machine) else "prior"
        return 1.0, scale_sd**2, ZETA_PRIOR, ZETA_PRIOR_LOG_SD**2, source, {}
    log_s = np.log([b.scale for b, _ in bases])
    var_s = max(float(np.median([b.cov[1, 1] for b, _ in bases])),
                float(np.var(log_s)) if len(bases) > 1 else 0.0)
    zetas = np.array([float(r.get("zeta1", math.nan)) for _, r in bases])
    zetas = zetas[np.isfinite(zetas) & (zetas > 0)]
    zeta = float(np.median(zetas)) if zetas.size else ZETA_PRIOR
    var_z = max(ZETA_LOG_SD_MIN**2, float(np.var(np.log(zetas))) if zetas.size > 1 else 0.0)
    keys = set().union(*(b.machine_shift for b, _ in bases))
    shift = {k: tuple(np.median([b.machine_shift.get(k, (0.0, 0.0)) for b, _ in bases],
                                axis=0)) for k in keys}
    return float(np.exp(np.median(log_s))), var_s, zeta, var_z, "file", shift


def _basis_for(machine, pts, fb, delay=None) -> TrackBasis:
    """Iterate ``c1 = 2 zeta sqrt(k1 m1)`` with the pass's own track (twice is
    enough: ``k1`` above resonance hardly depends on ``c1``)."""
    scale, var_s, zeta, var_z, source, shift = fb
    cov = np.diag([var_z, var_s])
    k1_ref = 0.0  # above resonance, where rollers operate, until the track says
    c1 = 0.0
    d, d_sd = (math.nan, math.nan) if delay is None else (delay.delay_s, delay.std_s)
    for _ in range(2):
        b = TrackBasis(c1, scale, cov, k1_ref, source, shift, pulse_delay_s=d,
                       pulse_delay_std_s=d_sd)
        with np.errstate(invalid="ignore"):
            ks = track_k1(machine, pts, b)
        ks = ks[np.isfinite(ks)]
        if ks.size == 0:
            break
        k = float(np.median(ks))
        k1_ref, c1 = float(k), 2.0 * zeta * math.sqrt(float(k) * machine.m1_kg)
    return TrackBasis(c1, scale, cov, k1_ref, source, shift, pulse_delay_s=d,
                      pulse_delay_std_s=d_sd)


def _with_own(own: TrackBasis, fb) -> TrackBasis:
    """The pass's own ``c1`` (widened) with the file's scale, or its own scale
    too where the file has no sound pass."""
    var_c1 = max(float(own.cov[0, 0]), OWN_C1_LOG_SD_MIN**2)
    if fb[4] != "file":
        return TrackBasis(own.c1_ns_per_m, own.scale, np.diag([var_c1, own.cov[1, 1]]),
                          own.k1_ref_n_per_m, "sweep", own.machine_shift)
    scale, var_s, _, _, source, shift = fb
    return TrackBasis(own.c1_ns_per_m, scale, np.diag([var_c1, var_s]), own.k1_ref_n_per_m,
                      source, shift)


def _file_delay(results, machine):
    """The pulse delay the file's sound sweep passes measure (:mod:`.pulse_delay`),
    or None (no such pass: the prior stands)."""
    per_pass = []
    for r in results:
        pts, own = r.track_points, r.track_basis
        if r.status == "ok" and pts is not None and pts.phase_absolute and own is not None \
                and own.source == "sweep":
            per_pass.append(pass_delay(r.machine or machine, pts, own))
    return recording_delay(per_pass, floor_s=pulse_latency_floor(machine))


def _delay_warning(delay, source: str) -> str:
    head = (f"{source}: the phase pulse lags the model's force phase by "
            f"{1e3 * delay.delay_s:.3f} +- {1e3 * delay.std_s:.3f} ms (from the steady parts of "
            f"{delay.n_passes} sweep pass(es)); taken off the pulse evidence of every pass. ")
    if delay.viscous_excluded:
        return head + (
            f"Read against a viscous soil the phase would say {1e3 * delay.viscous_s:.3f} ms, "
            "a pulse stamped early, which no pickup does: the soil damps less at the operating "
            "speed than a dashpot fitted to the sweeps: a frequency-independent loss. The "
            "passes whose sweeps could not tell the law are read under it (damping_law "
            "loss_factor)")
    return head + ("A pulse delay, the drum sensor's phase response and a soil damping other "
                   "than viscous are confounded in these data: the figure holds them "
                   "together, between the readings of a viscous soil and a "
                   "frequency-independent loss")


def _under_pulse_law(results, machine):
    """``(results, delay, measured)``: the file's passes, read under the loss
    factor where the pulse ruled the dashpot out (the law their sweeps left
    open, :func:`.law_pass.with_pulse_law`), the pulse delay then taken off,
    and the delay as first measured (its warning's); delays None without one."""
    measured = _file_delay(results, machine)
    if measured is None or not measured.viscous_excluded:
        return results, measured, measured
    results = [with_pulse_law(r) if r.status == "ok" else r for r in results]
    return results, _file_delay(results, machine), measured


def open_pass_basis(results, machine, pass_machine, pts) -> TrackBasis:
    """The basis a pass still being driven tracks on: the finished passes'
    (``results``, read under the loss factor where the pulse ruled the
    dashpot out, as :func:`complete_tracks` does) with their pulse delay, or
    the prior before any; ``pass_machine`` is the pass's own (its setting)."""
    results, delay, _ = _under_pulse_law(results, machine)
    return _basis_for(pass_machine, pts, file_basis(results, machine), delay)


def complete_tracks(results, machine, no_sweep) -> tuple[list, list[str]]:
    """Every pass result with a track: those still holding ``track_points``
    get one on the file's basis (:func:`file_basis`); with the phase pulse, on
    the pulse delay the file's sweeps measure. Also the file's warnings.

    Parameters
    ----------
    results : list of PassResult
        A file's passes, in order.
    machine : pipeline.model.Machine or None
    no_sweep : list of bool
        Per pass: the pass has neither run-up nor run-down.

    Returns
    -------
    (list of PassResult, list of str)
    """
    todo = [i for i, r in enumerate(results) if r.track_points is not None]
    if not todo or machine is None:
        return list(results), []
    results, delay, measured = _under_pulse_law(results, machine)
    told = [] if measured is None else [_delay_warning(measured, results[0].source)]
    fb = file_basis(results, machine)
    out = list(results)
    # sound sweep passes first (held back for the file's pulse delay): their
    # tracks' disagreement with their sweeps is the sensors' (.track_ends)
    sound = [i for i in todo if results[i].status == "ok" and results[i].track_basis is not None
             and results[i].track_basis.source == "sweep"]
    for i in sound:
        out[i] = _attached(results[i], machine, results[i].track_basis, delay, no_sweep[i], 0.0)
    found = (float(r.row.get("k1_track_systematic", 0.0)) for r in out if r.track is not None)
    systematic = max((v for v in found if v > 0), default=0.0)  # NaN: not measured
    for i in (i for i in todo if i not in sound):
        r = results[i]
        m = r.machine or machine  # the pass's own machine: its amplitude setting
        own = r.track_basis
        basis = _with_own(own, fb) if own is not None else _basis_for(m, r.track_points, fb,
                                                                       delay)
        out[i] = _attached(r, machine, basis, delay, no_sweep[i], systematic)
    return out, told


def _attached(r, machine, basis: TrackBasis, delay, no_sweep: bool, systematic: float):
    """``r`` with its track on ``basis``, the file's pulse delay in it (with the pulse)."""
    pts = r.track_points
    if delay is not None and pts.phase_absolute:
        basis = replace(basis, pulse_delay_s=delay.delay_s, pulse_delay_std_s=delay.std_s)
    return attach_track(r, r.machine or machine, pts, basis, no_sweep, systematic)

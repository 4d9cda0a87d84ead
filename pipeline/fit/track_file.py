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

import numpy as np

from pipeline.model.tolerances import scale_tolerance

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


def _basis_for(machine, pts, fb) -> TrackBasis:
    """Iterate ``c1 = 2 zeta sqrt(k1 m1)`` with the pass's own track (twice is
    enough: ``k1`` above resonance hardly depends on ``c1``)."""
    scale, var_s, zeta, var_z, source, shift = fb
    cov = np.diag([var_z, var_s])
    k1_ref = 0.0  # above resonance, where rollers operate, until the track says
    c1 = 0.0
    for _ in range(2):
        b = TrackBasis(c1, scale, cov, k1_ref, source, shift)
        with np.errstate(invalid="ignore"):
            ks = track_k1(machine, pts, b)
        ks = ks[np.isfinite(ks)]
        if ks.size == 0:
            break
        k = float(np.median(ks))
        k1_ref, c1 = float(k), 2.0 * zeta * math.sqrt(float(k) * machine.m1_kg)
    return TrackBasis(c1, scale, cov, k1_ref, source, shift)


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


def complete_tracks(results, machine, no_sweep) -> list:
    """Every pass result with a track: those still holding ``track_points``
    get one on the file's basis (:func:`file_basis`).

    Parameters
    ----------
    results : list of PassResult
        A file's passes, in order.
    machine : pipeline.model.Machine or None
    no_sweep : list of bool
        Per pass: the pass has neither run-up nor run-down.
    """
    todo = [i for i, r in enumerate(results) if r.track_points is not None]
    if not todo or machine is None:
        return list(results)
    fb = file_basis(results, machine)
    # the sensors' disagreement with the sweeps is the machine's (.track_ends)
    found = (float(r.row.get("k1_track_systematic", 0.0)) for r in results
             if r.track is not None)
    systematic = max((v for v in found if v > 0), default=0.0)  # NaN: not measured
    out = list(results)
    for i in todo:
        pts, own = results[i].track_points, results[i].track_basis
        basis = _with_own(own, fb) if own is not None else _basis_for(machine, pts, fb)
        out[i] = attach_track(results[i], machine, pts, basis, no_sweep[i], systematic)
    return out

"""A pass's stiffness track into its row: the track's statistics, the
heterogeneity warning and, for a pass without a sweep whose force phase the
phase pulse gives, its ``k1`` (contract v2 ``k1_evidence = pulse``)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pipeline.model import natural_modes
from pipeline.model.priors import widened_high

from ..model.priors import Z95
from ..results.fit import PassResult, StiffnessTrack
from .columns import TRACK_COLUMNS
from .heterogeneity import Heterogeneity, heterogeneity_test
from .track import TRACK_STEP_S, TrackBasis, stiffness_track
from .track_ends import ends_disagreement, ends_warning, with_systematic
from .track_zones import pass_level, soft_zones, track_disagreement, zone_warning
from .verdict import MAX_K1_REL_STD

#: Points a track needs for its statistics and for a pulse ``k1``.
MIN_POINTS = 10
#: Bases a ``pulse`` k1 may stand on: the contract's "scale known from the
#: file's sweeps or declared".
PULSE_BASES = ("sweep", "file", "declared")



def track_stats(track: StiffnessTrack) -> dict[str, object]:
    """Median, minimum, maximum, coefficient of variation, point count, share
    of weak points and the heterogeneity ratio (:mod:`.heterogeneity`) over
    the points with a value."""
    have = np.isfinite(track.k1_n_per_m)
    k = track.k1_n_per_m[have]
    out: dict[str, object] = dict.fromkeys(TRACK_COLUMNS, math.nan)
    out.update(k1_track_points=int(k.size), k1_track_basis=track.basis)
    if k.size < MIN_POINTS:
        return out
    out.update(k1_track_median_n_per_m=float(np.median(k)), k1_track_min_n_per_m=float(k.min()),
               k1_track_max_n_per_m=float(k.max()), k1_track_cv=float(np.std(k) / np.mean(k)),
               k1_track_weak_fraction=float(np.mean(track.flag[have] == "weak")),
               k1_track_heterogeneity=track_heterogeneity(track).ratio)
    return out


def track_heterogeneity(track: StiffnessTrack) -> Heterogeneity:
    """The heterogeneity test of the track (:func:`.heterogeneity.heterogeneity_test`)."""
    return heterogeneity_test(track.t_s, track.k1_n_per_m, track.resolution_s)


def heterogeneity_warning(track: StiffnessTrack, stats: dict) -> str | None:
    """The warning that the soil varies along the lane, or None (no ``;``)."""
    het = track_heterogeneity(track)
    if not het.varies:
        return None
    return (f"k1 along the pass varies from {stats['k1_track_min_n_per_m'] / 1e6:.1f} to "
            f"{stats['k1_track_max_n_per_m'] / 1e6:.1f} MN/m, {het.ratio:.1f} x its track's "
            f"short-lag noise ({100 * het.noise_rel_std:.2f} %) where even soil stays below "
            f"{het.threshold:.2f}: the soil varies along the lane (see k1_track)")


def pulse_k1(track: StiffnessTrack) -> tuple[float, float, float, float] | None:
    """The pass's ``k1`` from its pulse track: the median of its points, with
    the points' shared uncertainty whole and their own averaged over the
    independent stretches (one per resolution); ``(k1, low, high, rel_std)``."""
    have = np.isfinite(track.k1_n_per_m)
    if np.count_nonzero(have) < MIN_POINTS:
        return None
    logk = np.log(track.k1_n_per_m[have])
    n_eff = max(1.0, have.sum() * TRACK_STEP_S / max(track.resolution_s, TRACK_STEP_S))
    sd = math.hypot(float(np.median(track.k1_rel_std_shared[have])),
                    float(np.median(track.k1_rel_std_pass[have])) / math.sqrt(n_eff))
    mid = float(np.median(logk))
    return math.exp(mid), math.exp(mid - Z95 * sd), math.exp(mid + Z95 * sd), sd


def attach_track(result: PassResult, machine, pts, basis: TrackBasis,
                 no_sweep: bool, file_systematic: float = 0.0) -> PassResult:
    """``result`` with its track, the track's columns and warnings; a pass
    without a sweep gets a ``pulse`` ``k1`` where the pulse and a known scale
    determine it. ``file_systematic``: the largest ``k1_track_systematic`` of
    the file's passes, carried by a track without a sweep of its own."""
    track = stiffness_track(machine, pts, basis)
    row, warnings = dict(result.row), list(result.warnings)
    head = f"{result.source}: pass {result.pass_no}: "
    stats = track_stats(track)
    row.update(stats)
    if result.status == "ok" and basis.source == "sweep":
        # the sweep's ends and the track's measure the same soil (.track_ends)
        found = ends_disagreement(track, row, basis.k1_shift)
        row.update(k1_track_sweep_z=found["z"], k1_track_systematic=found["delta"])
        if found["delta"] > 0:
            track = with_systematic(track, found["delta"], machine)
            warnings.append(head + ends_warning(found))
    elif file_systematic > 0:
        # the machine's sensors are the same in every pass of the file
        track = with_systematic(track, file_systematic, machine)
        row["k1_track_systematic"] = file_systematic
        warnings.append(head + ends_warning({"file": True, "delta": file_systematic}))
    varies = heterogeneity_warning(track, stats) if stats["k1_track_points"] >= MIN_POINTS \
        else None
    if varies:
        warnings.append(head + varies)
    if basis.source == "prior":
        warnings.append(head + "the stiffness track's c1 and amplitude scale are priors (no "
                               "sweep in the file): its intervals are wide")
    status, message = result.status, result.message
    if no_sweep and status == "not_identifiable" and track.evidence == "pulse" \
            and basis.source in PULSE_BASES:
        status, message = _pulse_status(row, machine, track, head, warnings)
    warnings += [head + w for w in _findings(row, track)]
    row["status"], row["message"] = status, message
    row["warnings"] = "; ".join(w.split(": ", 2)[-1] for w in warnings)
    return replace(result, status=status, message=message, row=row, warnings=tuple(warnings),
                   track=track, track_basis=basis, track_points=None)


def _findings(row, track) -> list[str]:
    """The track's located soft zones and its disagreement with the pass, in words."""
    level, low = pass_level(row, track)
    out = [zone_warning(z) for z in soft_zones(track, level, low)]
    disagree = track_disagreement(row, track)
    return out + ([disagree] if disagree else [])


def _pulse_status(row, machine, track, head, warnings) -> tuple[str, str]:
    if row.get("m0r_evidence", "x") == "":
        listed = ", ".join(f"{v:g}" for v in machine.m0r_settings_kgm)
        return "not_identifiable", (
            f"no sweep and no amplitude setting logged: which of the declared settings "
            f"({listed} kg m) drove the pass cannot be told from its amplitude alone (the "
            "stiffness and the force trade off); no k1")
    got = pulse_k1(track)
    if got is None:
        return "not_identifiable", "no sweep, and too few steady points for the phase pulse"
    k, lo, hi, sd = got
    hi = widened_high(k, hi, machine)  # the vibrating mass only adds to m1
    if sd > MAX_K1_REL_STD * 2:
        return "not_identifiable", (f"no sweep; the phase pulse determines k1 only to "
                                    f"+-{100 * Z95 * sd:.1f} %")
    wn = natural_modes(machine, k).omega_n_rad_s
    row.update(k1_n_per_m=k, k1_low_n_per_m=lo, k1_high_n_per_m=hi, k1_rel_std=sd,
               k1_evidence="pulse", omega_n1_rad_s=wn[0], omega_n2_rad_s=wn[1],
               omega_n3_rad_s=wn[2],
               c1_ns_per_m=float(np.nanmedian(track.c1_ns_per_m)))
    warnings.append(head + f"k1 from the phase pulse in steady operation (scale from the "
                           f"{'file' if track.basis == 'file' else track.basis})")
    return "ok", ""

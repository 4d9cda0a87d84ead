"""The stiffness track: ``k1`` along a pass, point by point through its steady
operation, from the drum's order-1 response against the 3-DOF model.

The soil spring acts on the drum alone, so the model's drum receptance is
``H11 = 1 / (k1 + i omega c1 + D(omega))`` with ``D`` the dynamic stiffness of
the drum on its mounts and chassis (:func:`pipeline.model.drum_dynamic_stiffness`).
A measured displacement amplitude ``X1`` (the drum's order 1 over
``-omega^2``) against the force ``F0 = m0r omega^2``, through the amplitude
scale ``s`` the sweep fit found (drum gain and ``m0r`` against the machine
file), gives in closed form:

- ``amplitude`` evidence, ``|X1|`` only (no force phase): with ``c1`` from the
  sweep fit, ``k1 = -Re D -+ sqrt(R^2 - (omega c1 + Im D)^2)``,
  ``R = s F0 / |X1|``; the minus root above the drum-soil resonance, where
  rollers operate;
- ``pulse`` evidence, ``X1`` relative to the force's phase (the eccentric's
  phase pulse): ``k1 + i omega c1 = s F0 / X1 - D``, both at each instant.

The frame sensors add nothing: given the drum's motion the chassis equations
do not contain ``k1``.

Resolution. A point is the order tracker's Gaussian low-pass of width
``sigma_t`` (0.118 s): it averages about ``2.355 sigma_t`` = 0.28 s (full
width at half height), and a step of ``k1`` rises 10-90 % over ``2.56 sigma_t``
= 0.30 s (0.33 m at 4 km/h). Points every 0.1 s sample that resolution; they
are correlated over about 0.3 s.

The interval of each point adds, in ``log k1``: the sensor noise (the drum's
noise floor in one order's band), a model floor of
:data:`pipeline.fit.adequacy.MODEL_FLOOR` of the amplitude, the tracker's
frequency error, the sweep fit's uncertainty of ``c1`` and the scale (their
covariance), and every machine-file tolerance, to first order with the shifts
of ``c1`` and the scale the same tolerance causes in the sweep fit; with the
pulse, its timing, ``phase_ref_rad`` and ``phase_pulse_delay_s`` too. A
point whose 95 % interval reaches more than :data:`WEAK_HALF_WIDTH` of its
``k1`` to either side is ``weak``: too wide to tell one pass from the next
(:func:`weak_flags`). The amplitude's leverage on ``k1`` (above resonance about
``r^2 - 1``) is one cause among several; the interval holds them all.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from pipeline.model import drum_dynamic_stiffness
from pipeline.model.priors import pulse_delay_prior, widened_high
from pipeline.model.tolerances import LOG, perturbed_value, tolerance_kind

from ..model.priors import Z95
from ..results.fit import StiffnessTrack
from .adequacy import MODEL_FLOOR
from .budget import PROPAGATED_KEYS
from .damping_law import bracketed, hysteretic_c1, lane_c1, law_c1, law_verdict

#: Spacing of the track's points (s); see the module notes on resolution.
TRACK_STEP_S = 0.1
#: Half-width of a point's 95 % interval (relative to its ``k1``, the wider
#: side before the vibrating mass's one-sided widening) beyond which the point
#: is ``weak``: a pass's gain on the next is typically 10 to 30 %, so an
#: interval of +-25 % cannot show it. Ordinary passes of the samples have 11 to
#: 16 %.
WEAK_HALF_WIDTH = 0.25
#: Relative finite-difference step of the sensitivities.
FD = 1e-5


@dataclass(frozen=True)
class TrackPoints:
    """The drum's response at the track's points (from the tracking stage).

    ``x1_m`` is the complex displacement amplitude relative to the tracked
    excitation phase (``-A / omega^2`` of the drum's order 1); ``noise_m`` the
    1-sigma of each of its components from the sensor's noise floor;
    ``usable`` False where the frame is invalid or vibration is off;
    ``lifted`` True where contact was judged lost.
    """

    t_s: np.ndarray
    x1_m: np.ndarray
    omega_rad_s: np.ndarray
    omega_std_rad_s: np.ndarray
    usable: np.ndarray
    lifted: np.ndarray
    noise_m: np.ndarray
    resolution_s: float
    phase_absolute: bool = False
    phase_std_rad: float = float("nan")


@dataclass(frozen=True)
class TrackBasis:
    """What a track takes from a sweep fit: ``c1``, the amplitude scale, their
    covariance in logs, their shifts under each machine tolerance, and a
    reference ``k1`` that says on which side of resonance the pass operates.
    ``source`` says where it came from (``sweep``, ``file`` or ``prior``).
    ``pulse_delay_s`` and its 1-sigma: the phase pulse's delay still to take
    off the pulse evidence (beyond the machine file's ``phase_pulse_delay_s``,
    which the tracker took off), as the recording's sweeps measured it
    (:mod:`.pulse_delay`); NaN: the prior of
    :func:`pipeline.model.priors.pulse_delay_prior`."""

    c1_ns_per_m: float
    scale: float
    cov: np.ndarray
    k1_ref_n_per_m: float
    source: str
    machine_shift: dict = field(default_factory=dict)
    #: ``key -> d log k1`` of the sweep fit under one standard deviation of the key
    k1_shift: dict = field(default_factory=dict)
    pulse_delay_s: float = float("nan")
    pulse_delay_std_s: float = float("nan")
    #: the soil's damping law (:func:`.damping_law.law_verdict`): ``viscous`` or
    #: ``loss_factor`` decided by the sweeps, ``either`` (the other law's
    #: reading in ``law_alt``: ``(c1, scale, omega_ref, n)``), "" unknown
    law: str = ""
    law_n: float = 0.0
    omega_ref_rad_s: float = float("nan")
    law_alt: tuple | None = None

    def c1_at(self, omega_rad_s, c1_ns_per_m=None):
        """``c1`` at each frequency under the basis's law (N s/m)."""
        c1 = self.c1_ns_per_m if c1_ns_per_m is None else c1_ns_per_m
        return law_c1(c1, omega_rad_s, self.omega_ref_rad_s, self.law_n)

    def other_law(self, machine, omega_rad_s) -> tuple | None:
        """``(c1 per point, scale)`` of the law the sweeps did not exclude
        beside the basis's own, or None where they decided it: the loss
        factor's refit, or without one the loss factor with the basis's own
        damping at resonance (:func:`.damping_law.hysteretic_c1`)."""
        if self.law in ("viscous", "loss_factor"):
            return None
        if self.law_alt is not None:
            c1, scale, w_ref, n = self.law_alt
            return law_c1(c1, omega_rad_s, w_ref, n), scale
        if not (np.isfinite(self.k1_ref_n_per_m) and self.k1_ref_n_per_m > 0
                and self.c1_ns_per_m > 0):
            return None
        return hysteretic_c1(machine, self.c1_ns_per_m, omega_rad_s,
                             self.k1_ref_n_per_m), self.scale

    def delay(self, machine) -> tuple[float, float]:
        """The pulse delay to take off (s) and its 1-sigma (s)."""
        if np.isfinite(self.pulse_delay_s):
            return float(self.pulse_delay_s), float(self.pulse_delay_std_s)
        prior, sd = pulse_delay_prior(machine)
        return prior - float(machine.phase_pulse_delay_s), sd


def basis_from_fit(fit) -> TrackBasis | None:
    """The basis of a converged :class:`~pipeline.results.fit.K1Fit`, else None."""
    if fit is None or not fit.converged or fit.c1_scale_cov is None \
            or not np.isfinite(fit.k1_n_per_m):
        return None
    basis = TrackBasis(fit.c1_ns_per_m, fit.scale, np.asarray(fit.c1_scale_cov, float),
                       fit.k1_n_per_m, "sweep", dict(fit.machine_shift),
                       dict(fit.k1_machine_shift))
    alt, law = fit.law_alt, law_verdict(fit.law_alt)
    if law == "loss_factor":  # the sweeps decided: the track reads the loss factor
        return replace(basis, c1_ns_per_m=alt["c1"], scale=alt["scale"], k1_ref_n_per_m=alt["k1"],
                       law=law, law_n=1.0, omega_ref_rad_s=alt["omega_ref"])
    return replace(basis, law=law, law_alt=(alt["c1"], alt["scale"], alt["omega_ref"], 1.0)
                   if law == "either" else None)


def solve_points(machine, omega, x1, scale, c1, branch, pulse: bool):
    """``(k1, c1)`` at each point (N/m, N s/m), NaN where the amplitude
    admits no stiffness (above the model's resonance peak for this ``c1``)."""
    d = drum_dynamic_stiffness(machine, omega)
    f0 = machine.m0r_kgm * omega**2
    with np.errstate(divide="ignore", invalid="ignore"):
        if pulse:
            z = scale * f0 / x1 - d
            return z.real, z.imag / omega
        r = scale * f0 / np.abs(x1)
        q = omega * c1 + d.imag
        root = np.sqrt(r * r - q * q)
        return -d.real + branch * root, np.broadcast_to(c1, omega.shape).astype(float)


def _log_k1(machine, pts, x1, basis, branch, pulse, omega=None, scale=None, c1=None):
    omega = pts.omega_rad_s if omega is None else omega
    if pulse:
        # a pulse stamped late by d puts the tracked phase omega d behind the
        # shaft's: the measured phasor leads the true one by exp(i omega d)
        x1 = x1 * np.exp(-1j * omega * basis.delay(machine)[0])
    k, c = solve_points(machine, omega, x1, basis.scale if scale is None else scale,
                        basis.c1_at(omega, c1), branch, pulse)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.log(k), c


def _machine_shifts(machine, pts, basis, branch, pulse, base, g_c1, g_s) -> dict:
    """``key -> d log k1`` per point under one standard deviation of the key."""
    out = {}
    for key in PROPAGATED_KEYS:
        sigma = machine.tolerance(key)
        v = float(getattr(machine, key))
        if sigma <= 0 or (tolerance_kind(key) == LOG and v == 0.0):
            continue
        m = replace(machine, **{key: perturbed_value(v, key, FD)})
        direct = (_log_k1(m, pts, pts.x1_m, basis, branch, pulse)[0] - base) / FD * sigma
        dc1, ds = basis.machine_shift.get(key, (0.0, 0.0))
        out[key] = direct + g_c1 * dc1 + g_s * ds
    return out


def branch_of(machine, pts, basis) -> np.ndarray:
    """-1 where the reference soil puts the operating speed above the drum-soil
    resonance (``k1 + Re D < 0``), +1 below."""
    d = drum_dynamic_stiffness(machine, pts.omega_rad_s)
    return np.where(basis.k1_ref_n_per_m + d.real < 0.0, -1.0, 1.0)


def _variances(machine, pts, basis, branch, pulse, base):
    """Variance of ``log k1`` per point by source, the amplitude sensitivity and
    the sensitivity to a relative error of the complex response."""
    x1, w = pts.x1_m, pts.omega_rad_s
    g_amp = (_log_k1(machine, pts, x1 * (1 + FD), basis, branch, pulse)[0] - base) / FD
    g_w = (_log_k1(machine, pts, x1, basis, branch, pulse, omega=w * (1 + FD))[0]
           - base) / (FD * w)
    g_s = (_log_k1(machine, pts, x1, basis, branch, pulse, scale=basis.scale * (1 + FD))[0]
           - base) / FD
    g_c1 = (_log_k1(machine, pts, x1, basis, branch, pulse,
                    c1=basis.c1_ns_per_m * (1 + FD))[0] - base) / FD
    rel_noise = pts.noise_m / np.abs(x1)
    if pulse:
        # isotropic noise: the quadrature component moves k1 through the phase
        g_phase = (_log_k1(machine, pts, x1 * np.exp(1j * FD), basis, branch, pulse)[0]
                   - base) / FD
        noise = (g_amp**2 + g_phase**2) * rel_noise**2
        timing = g_phase**2 * np.nan_to_num(pts.phase_std_rad) ** 2
        # the reference angle and the delay are the same for every point
        declared = g_phase**2 * (machine.tolerance("phase_ref_rad") ** 2
                                 + (w * basis.delay(machine)[1]) ** 2)
        g_c1 = np.zeros_like(base)  # measured at the point, not taken from the sweep
        g_x1 = np.hypot(g_amp, g_phase)
    else:
        noise = g_amp**2 * rel_noise**2
        timing = declared = np.zeros_like(base)
        g_x1 = np.abs(g_amp)
    g = np.stack([g_c1, g_s], axis=-1)
    fit = np.einsum("ni,ij,nj->n", g, basis.cov, g) + declared
    shifts = _machine_shifts(machine, pts, basis, branch, pulse, base, g_c1, g_s)
    return {
        "noise": noise + (g_amp * MODEL_FLOOR) ** 2,
        "tracking": (g_w * pts.omega_std_rad_s) ** 2 + timing,
        "fit": fit,
        "machine": sum((v**2 for v in shifts.values()), np.zeros_like(base)),
    }, g_amp, g_x1, shifts


def _law_readings(machine, pts, basis, branch, k1) -> np.ndarray:
    """``k1`` at each point (2, n) under the two readings amplitudes cannot
    exclude (:mod:`.damping_law`): the damping law the sweeps left open
    (:meth:`TrackBasis.other_law`), and ``c1`` following the stiffness along
    the lane as ``k1^0.5`` (iterated twice: above resonance ``k1`` hardly
    moves with ``c1``)."""
    w, x1, ref = pts.omega_rad_s, pts.x1_m, basis.k1_ref_n_per_m
    if not (np.isfinite(ref) and ref > 0 and basis.c1_ns_per_m > 0):
        return np.stack([k1, k1])
    other = basis.other_law(machine, w)
    law = k1 if other is None else solve_points(machine, w, x1, other[1], other[0], branch,
                                                False)[0]
    c1 = basis.c1_at(w)
    lane = k1
    for _ in range(2):
        lane, _ = solve_points(machine, w, x1, basis.scale,
                               np.nan_to_num(lane_c1(c1, lane, ref), nan=c1), branch, False)
    return np.stack([law, lane])


def weak_flags(flag: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """``flag`` with its ``good`` and ``weak`` points set anew from the 1-sigma
    ``sd`` of ``log k1`` (``lifted`` and ``invalid`` kept): ``weak`` where the
    95 % interval's half-width exceeds :data:`WEAK_HALF_WIDTH` of ``k1``."""
    out = np.array(flag, dtype="<U7", copy=True)
    wide = ~(np.expm1(Z95 * np.asarray(sd, float)) <= WEAK_HALF_WIDTH)  # NaN counts as wide
    judged = np.isin(out, ("good", "weak"))
    out[judged] = np.where(wide[judged], "weak", "good")
    return out


def track_k1(machine, pts: TrackPoints, basis: TrackBasis) -> np.ndarray:
    """``k1`` at each point (N/m, NaN where none), without its interval."""
    pulse = bool(pts.phase_absolute)
    lk, _ = _log_k1(machine, pts, pts.x1_m, basis, branch_of(machine, pts, basis), pulse)
    k = np.exp(lk)
    return np.where(pts.usable & ~pts.lifted & (k > 0), k, np.nan)


def stiffness_track(machine, pts: TrackPoints, basis: TrackBasis) -> StiffnessTrack:
    """``k1`` at each of ``pts`` with its 95 % interval (see the module notes).

    Parameters
    ----------
    machine : pipeline.model.Machine
        The machine file, with its tolerances.
    pts : TrackPoints
        From :func:`pipeline.fit.track_points.track_points`.
    basis : TrackBasis
        ``c1`` and the scale: from the pass's sweep fit, the file's other
        passes, or a prior.

    Returns
    -------
    StiffnessTrack
        ``evidence`` ``pulse`` where the excitation's phase is the force's
        (``pts.phase_absolute``), else ``amplitude``.
    """
    pulse = bool(pts.phase_absolute)
    branch = branch_of(machine, pts, basis)
    base, c1 = _log_k1(machine, pts, pts.x1_m, basis, branch, pulse)
    var, _, g_x1, shifts = _variances(machine, pts, basis, branch, pulse, base)
    sd_pass = np.sqrt(var["noise"] + var["tracking"])
    sd_shared = np.sqrt(var["fit"] + var["machine"])
    sd = np.hypot(sd_pass, sd_shared)
    ok = pts.usable & ~pts.lifted & np.isfinite(base) & np.isfinite(sd)
    flag = np.full(base.shape, "good", dtype="<U7")
    flag[pts.lifted] = "lifted"
    flag[~(pts.usable & np.isfinite(base) & np.isfinite(sd))] = "invalid"
    flag = weak_flags(flag, sd)
    nan = np.full(base.shape, np.nan)
    k1 = np.where(ok, np.exp(base), nan)
    low, high = np.exp(base - Z95 * sd), widened_high(k1, np.exp(base + Z95 * sd), machine)
    b_low = b_high = None
    if not pulse:  # with the pulse c1 is measured at the point, whatever the law
        b_low, b_high = bracketed(1.0, np.ones_like(base), np.ones_like(base),
                                  *_law_readings(machine, pts, basis, branch, k1) / k1)
        low, high = low * b_low, high * b_high
    return StiffnessTrack(
        t_s=pts.t_s, k1_n_per_m=k1,
        k1_low_n_per_m=np.where(ok, low, nan), k1_high_n_per_m=np.where(ok, high, nan),
        k1_bracket_low=b_low, k1_bracket_high=b_high,
        c1_ns_per_m=np.where(ok, c1, nan), omega_rad_s=pts.omega_rad_s,
        evidence="pulse" if pulse else "amplitude", flag=flag,
        resolution_s=pts.resolution_s, k1_rel_std_pass=np.where(ok, sd_pass, nan),
        k1_rel_std_shared=np.where(ok, sd_shared, nan), basis=basis.source,
        k1_sensitivity=np.where(ok, g_x1, nan),
        machine_shift={k: np.where(ok, v, nan) for k, v in shifts.items()})

"""The soil's damping law and what it does to ``k1``.

``k1`` is defined under the viscous (Kelvin-Voigt) law, the convention of the
drum-soil models behind commercial stiffness meters: a spring ``k1`` beside a
dashpot ``c1``. A soil need not damp that way. Its radiation damping is close
to viscous, but its material damping is nearly frequency independent
(hysteretic: a loss factor ``eta``, ``c1 = eta k1 / omega``).

The sweep fit's ``c1`` is fixed by the damping near the drum-soil resonance
``omega_r`` (``omega_n3`` at the fitted ``k1``), where the envelope peaks;
steady operation lies above it, at ``omega_op``. Between the two ends of the
law, the soil's damping force at ``omega_op`` is

    ``Im z(omega_op) = omega_op c1 (omega_r / omega_op)^q``,  ``q`` in [0, 1],

``q = 0`` viscous, ``q = 1`` a frequency-independent loss with the sweep's
damping at resonance. The steady amplitude fixes ``|k1 + i Im z + D|`` at
``omega_op``, so less damping there means a softer ``k1`` above resonance
(a stiffer one below it). Without the phase pulse the amplitudes cannot tell
the law (:func:`law_k1` gives its other end, which the interval reaches); with
the pulse its phase measures ``Im z`` directly, up to the pulse's latency,
and a latency cannot be negative (:func:`delay_posterior`).

Along a lane the soil's ``c1`` follows its stiffness as ``c1 ~ k1^p``, ``p``
between 0 (contact damping fixed: the contact strip narrows as the soil
stiffens) and 0.5 (constant damping ratio); a stiffness track without the
pulse carries that bracket in every point's interval (:func:`lane_c1`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import norm

from pipeline.model import drum_dynamic_stiffness, omega_n3

#: Law exponent of a frequency-independent loss (``q`` in the module notes).
HYSTERETIC_Q = 1.0
#: Upper end of the exponent of ``c1 ~ k1^p`` along a lane (constant ``zeta``).
LANE_P_MAX = 0.5
#: Likelihood ratio (twice the misfit's difference, in independent frames)
#: beyond which the sweeps' amplitudes decide the law: the other law's refit
#: is rejected. Hysteretic soils' sweeps fit both laws within 8 (the loss
#: factor's quasi-steady model is not exact); strongly damped viscous soils'
#: reject the loss factor by hundreds.
LAW_DECIDED_CHI2 = 25.0
#: Least share of the measured delay range a physical latency (>= the
#: prior's lower end) must keep for that bound to be applied; below it the
#: phase is off for a reason the prior does not know (the sensor's phase).
MIN_FEASIBLE_SHARE = 0.05

__all__ = ["HYSTERETIC_Q", "LANE_P_MAX", "LAW_DECIDED_CHI2", "bracketed", "delay_posterior",
           "hysteretic_c1", "lane_c1", "law_c1", "law_k1", "law_verdict"]


def law_verdict(law_alt: dict) -> str:
    """What a sweep fit's refit under the loss factor (``K1Fit.law_alt``) says:
    ``viscous`` or ``loss_factor`` where the other law's misfit is worse by
    :data:`LAW_DECIDED_CHI2`, ``either`` where the amplitudes cannot tell,
    ``""`` without a refit.

    Examples
    --------
    >>> law_verdict({"cost": 315.0, "cost_viscous": 25.0})
    'viscous'
    >>> law_verdict({"cost": 13.2, "cost_viscous": 12.3})
    'either'
    """
    if not law_alt:
        return ""
    lr = 2.0 * (float(law_alt["cost"]) - float(law_alt["cost_viscous"]))
    if lr > LAW_DECIDED_CHI2:
        return "viscous"
    if lr < -LAW_DECIDED_CHI2:
        return "loss_factor"
    return "either"


def law_c1(c1_ns_per_m, omega_rad_s, omega_ref_rad_s: float, law_n: float):
    """``c1`` at ``omega_rad_s`` of a law ``c1 (omega / omega_ref)^-n`` (N s/m):
    ``n = 0`` the dashpot, 1 a frequency-independent loss with ``c1`` the
    dashpot's at ``omega_ref`` (the drum-soil resonance)."""
    if not law_n:
        return c1_ns_per_m
    return c1_ns_per_m * (np.asarray(omega_rad_s, float) / omega_ref_rad_s) ** -law_n


def hysteretic_c1(machine, c1_ns_per_m, omega_rad_s, k1_ref_n_per_m: float):
    """The dashpot that puts a frequency-independent loss's damping force at
    ``omega_rad_s``, given the sweep's ``c1`` at the drum-soil resonance of
    ``k1_ref_n_per_m``: ``c1 omega_r / omega`` (N s/m; arrays work).

    Examples
    --------
    >>> from pipeline.model import Machine, omega_n3
    >>> m = Machine.paper()
    >>> w_r = omega_n3(m, 2e7)
    >>> round(float(hysteretic_c1(m, 5e4, 2 * w_r, 2e7)), 1)
    25000.0
    """
    w_r = omega_n3(machine, float(k1_ref_n_per_m))
    return np.asarray(c1_ns_per_m, float) * w_r / np.asarray(omega_rad_s, float)


def law_k1(machine, k1_n_per_m: float, c1_ns_per_m: float, omega_op_rad_s: float) -> float:
    """``k1`` (N/m) that gives the same steady drum amplitude at
    ``omega_op_rad_s`` as ``k1_n_per_m`` with a viscous ``c1_ns_per_m``, when
    the soil's loss is frequency independent instead (``q = 1``).

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> m = Machine.paper()
    >>> k = law_k1(m, 2e7, 6e4, 264.0)
    >>> bool(k < 2e7)  # above resonance: less damping, a softer soil
    True
    """
    w = float(omega_op_rad_s)
    if not (np.isfinite(w) and w > 0 and np.isfinite(k1_n_per_m)):
        return math.nan
    d = complex(np.ravel(drum_dynamic_stiffness(machine, w))[0])
    radius2 = (k1_n_per_m + d.real) ** 2 + (w * c1_ns_per_m + d.imag) ** 2
    q = w * float(np.ravel(hysteretic_c1(machine, c1_ns_per_m, w, k1_n_per_m))[0]) + d.imag
    branch = -1.0 if k1_n_per_m + d.real < 0.0 else 1.0
    return float(-d.real + branch * math.sqrt(max(radius2 - q * q, 0.0)))


def lane_c1(c1_ns_per_m: float, k1_n_per_m, k1_ref_n_per_m: float, p: float = LANE_P_MAX):
    """``c1`` at a point of stiffness ``k1_n_per_m`` when it follows the
    stiffness as ``k1^p`` from the sweep's ``(k1_ref, c1)`` (N s/m)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return c1_ns_per_m * (np.asarray(k1_n_per_m, float) / k1_ref_n_per_m) ** p


def bracketed(k1, low, high, *others):
    """``(low, high)`` moved out by each bracket end in ``others`` (the ``k1``
    another reading gives): a shift below ``k1`` lowers ``low`` by its ratio,
    one above raises ``high``; several multiply (taken as adding in log).
    NaN ends change nothing. Arrays work."""
    k1 = np.asarray(k1, float)
    lo, hi = np.asarray(low, float), np.asarray(high, float)
    for other in others:
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.asarray(other, float) / k1
        r = np.where(np.isfinite(r) & (r > 0), r, 1.0)
        lo, hi = lo * np.minimum(r, 1.0), hi * np.maximum(r, 1.0)
    return (float(lo), float(hi)) if lo.ndim == 0 else (lo, hi)


def delay_posterior(viscous_s: float, hysteretic_s: float, sd_s: float,
                    floor_s: float) -> tuple[float, float, bool]:
    """The pulse latency the steady phases allow, whatever the damping law.

    Each steady point's phase against the sweep's model says a delay: under
    the viscous law ``viscous_s``, under a frequency-independent loss
    ``hysteretic_s`` (:func:`hysteretic_c1`); a law between them says one
    between. With the law uniform on that range and the measurement's
    1-sigma ``sd_s``, the delay's likelihood is
    ``Phi((d_hi - d) / sd) - Phi((d_lo - d) / sd)``; a latency is at least
    ``floor_s`` (a pickup stamps late, never early), applied where the range
    keeps :data:`MIN_FEASIBLE_SHARE` of its weight above it.

    Returns
    -------
    (float, float, bool)
        The delay's mean and 1-sigma (s), and whether the latency's floor
        excludes the viscous law (the phase leads a dashpot's by more than
        the measurement allows).

    Examples
    --------
    A phase 0.33 ms early against a dashpot, about on time against a loss
    factor: the floor keeps the loss factor's reading.

    >>> m, sd, no_dashpot = delay_posterior(-3.3e-4, 0.2e-4, 0.7e-4, 0.0)
    >>> round(m * 1e3, 2), no_dashpot
    (0.05, True)

    One law: the measurement as it is, cut at the floor.

    >>> m, sd, _ = delay_posterior(5e-4, 5e-4, 0.7e-4, 0.0)
    >>> round(m * 1e3, 2), round(sd * 1e3, 2)
    (0.5, 0.07)

    A late pulse on either reading: the delay spans both.

    >>> m, sd, no_dashpot = delay_posterior(5e-4, 8e-4, 0.7e-4, 0.0)
    >>> round(m * 1e3, 2), round(sd * 1e3, 2), no_dashpot
    (0.65, 0.11, False)
    """
    lo, hi = sorted((float(viscous_s), float(hysteretic_s)))
    sd = max(float(sd_s), 1e-7)
    grid = np.linspace(min(lo, floor_s) - 5 * sd, max(hi, floor_s) + 5 * sd, 801)
    if hi - lo > 1e-3 * sd:
        w = norm.cdf((hi - grid) / sd) - norm.cdf((lo - grid) / sd)
    else:  # one reading (the law decided): the measurement's own normal
        w = norm.pdf((grid - lo) / sd)
    feasible = grid >= floor_s
    share = float(w[feasible].sum() / w.sum())
    if share >= MIN_FEASIBLE_SHARE:
        w = np.where(feasible, w, 0.0)
    mean = float(np.sum(w * grid) / np.sum(w))
    std = float(np.sqrt(np.sum(w * (grid - mean) ** 2) / np.sum(w)))
    viscous_excluded = share >= MIN_FEASIBLE_SHARE and float(viscous_s) + 2.0 * sd < floor_s
    return mean, std, viscous_excluded

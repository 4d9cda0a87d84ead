"""The uncertainty budget of ``k1``: what the noise, the tracking, the sensors'
calibration and the machine file's tolerances each contribute.

The fit's parameters ``p`` minimize ``|r(p, theta)|^2`` with ``theta`` the
machine file's values. A tolerance ``sigma_j`` on ``theta_j`` moves the optimum
by ``dp/dtheta_j = -(J^T J)^-1 J^T dr/dtheta_j`` (first order, ``J`` the
weighted Jacobian with the prior rows), so ``log k1`` gains the variance
``sum_j (dp_0/dtheta_j sigma_j)^2``. What the parameters cannot absorb,
``|dr/dtheta_j + J dp/dtheta_j|^2 sigma_j^2``, is misfit the tolerances
explain, which the goodness-of-fit test expects on top of the noise.

``m0r`` and the drum accelerometer's gain enter the drum's acceleration as one
factor: the fitted amplitude scale carries them (its prior row), not this
propagation. ``m1`` is the reference of what the drum data identify
(``k1 / m1``), so its tolerance passes into ``k1`` almost one to one: no
interval can be narrower.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.model.tolerances import LOG, perturbed_value, tolerance_kind

from .problem import EnvelopeProblem

#: Machine-file keys whose tolerance is propagated (``m0r`` is in the scale).
PROPAGATED_KEYS = ("m1_kg", "m2_kg", "m3_kgm2", "m23_kgm", "k2_n_per_m", "k3_n_per_m",
                   "a_m", "b_m", "c2_ns_per_m", "c3_ns_per_m")
#: Finite-difference step of a tolerance sensitivity (relative, log or absolute m).
STEP = 1e-3


@dataclass(frozen=True)
class MachineSensitivity:
    """First-order effect of the machine file's tolerances on the fit.

    Attributes
    ----------
    var_log_k1 : float
        Variance of ``log k1`` from all propagated tolerances.
    per_key : dict
        ``key -> 1-sigma of log k1`` from that key alone.
    d_theta : dict
        ``key -> (sigma_j, dr/dtheta_j)`` over the data rows, kept for the
        per-segment refits.
    dp : dict
        ``key -> dp/dtheta_j sigma_j``: the shift of every fitted parameter
        under one standard deviation of the key (the stiffness track carries
        the shifts of ``c1`` and the scale into its points).
    """

    var_log_k1: float
    per_key: dict
    d_theta: dict
    dp: dict


def _perturbed(prob: EnvelopeProblem, key: str, h: float):
    return prob.with_machine(**{key: perturbed_value(float(getattr(prob.machine, key)), key, h)})


def machine_sensitivity(prob: EnvelopeProblem, p: np.ndarray, J: np.ndarray,
                        cov: np.ndarray) -> MachineSensitivity:
    """Propagate the machine file's tolerances into ``log k1`` (see the module notes).

    Parameters
    ----------
    prob : EnvelopeProblem
        At its final weight, with every segment active.
    p : ndarray
        The fitted parameters.
    J : ndarray (rows, npar)
        Weighted Jacobian of ``prob.residuals`` at ``p`` (data rows, then priors).
    cov : ndarray (npar, npar)
        ``(J^T J)^-1``.
    """
    n = prob.n_data()
    base = [prob.scale(p) * prob.unscaled(p, j) for j in prob.active]
    var = 0.0
    per_key: dict[str, float] = {}
    d_theta: dict[str, tuple[float, np.ndarray]] = {}
    shifts: dict[str, np.ndarray] = {}
    for key in PROPAGATED_KEYS:
        sigma = prob.machine.tolerance(key)
        v = float(getattr(prob.machine, key))
        if sigma <= 0 or (tolerance_kind(key) == LOG and v == 0.0):
            continue  # a factor on zero damping changes nothing
        m = _perturbed(prob, key, STEP)
        dr = np.zeros(J.shape[0])
        dr[:n] = -np.concatenate([(prob.scale(p) * prob.unscaled(p, j, machine=m) - b)
                                  for j, b in zip(prob.active, base, strict=True)]) \
            / (STEP * prob.weight)
        if not np.all(np.isfinite(dr)):
            continue
        dp = -cov @ (J.T @ dr)
        per_key[key] = abs(float(dp[0])) * sigma
        var += per_key[key] ** 2
        d_theta[key] = (sigma, dr[:n])
        shifts[key] = dp * sigma
    return MachineSensitivity(var, per_key, d_theta, shifts)


def row_contributions(J: np.ndarray, cov: np.ndarray, n: int) -> tuple[float, np.ndarray]:
    """Variance of ``log k1`` from the data rows together, and from each prior row.

    With unit-variance weighted rows, ``cov = G G^T`` for ``G = cov J^T``, so
    ``var(log k1) = sum_i G_0i^2`` splits exactly by rows.
    """
    g0 = (cov @ J.T)[0]
    return float(np.sum(g0[:n] ** 2)), g0[n:] ** 2

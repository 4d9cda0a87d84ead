"""Soil that varies along a pass: ready-made ``PassSpec.k1_factor`` builders.

Each builder describes the soil as a function of the distance travelled
``x = v t`` (m) and returns a callable of the time ``t`` (s from the pass's
run-up start, so ``x`` is measured from where the vibration starts), giving
the factor on the pass's ``k1_n_per_m``. The same factor holds before the
run-up and after the run-down (negative ``x`` or beyond the lane's end): the
soil there is whatever the profile gives at that distance.

The builders are frozen dataclasses: callable, and with :meth:`as_dict` for
the truth sidecar, so a log's truth says which soil it was made on.

Edges: a sharp edge (``edge_m = 0``) is a jump; a smooth one is a raised
cosine of width ``edge_m`` centred on the nominal position, so a soft spot's
width at half depth is its ``length_m`` either way.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .profiles import PassSpec


def _check_speed(v: float) -> None:
    if not v > 0:
        raise ValueError(f"travel_speed_m_s = {v!r}: must be > 0")


def _edge(x_m: np.ndarray, at_m: float, width_m: float) -> np.ndarray:
    """0 before ``at_m``, 1 after; a raised cosine over ``width_m`` centred there."""
    if width_m <= 0:
        return (x_m >= at_m).astype(float)
    s = np.clip((x_m - at_m) / width_m + 0.5, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * s))


@dataclass(frozen=True)
class Gradient:
    """``k1`` changing linearly with distance between two places.

    Parameters
    ----------
    factor_start, factor_end : float
        Factor on ``k1`` at ``x_start_m`` and at ``x_end_m`` (constant outside).
    x_start_m, x_end_m : float
        Where the change begins and ends (m from the run-up start).
    travel_speed_m_s : float
        Travel speed (m/s): ``x = v t``.
    """

    factor_start: float
    factor_end: float
    x_start_m: float
    x_end_m: float
    travel_speed_m_s: float

    def __post_init__(self) -> None:
        _check_speed(self.travel_speed_m_s)
        if not self.x_end_m > self.x_start_m:
            raise ValueError(f"gradient from {self.x_start_m} m to {self.x_end_m} m: "
                             "the end must lie beyond the start")
        if not (self.factor_start > 0 and self.factor_end > 0):
            raise ValueError("gradient factors must be > 0")

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        x = self.travel_speed_m_s * np.asarray(t_s, dtype=float)
        s = np.clip((x - self.x_start_m) / (self.x_end_m - self.x_start_m), 0.0, 1.0)
        return self.factor_start + (self.factor_end - self.factor_start) * s

    def as_dict(self) -> dict:
        return {"kind": "gradient", **asdict(self)}


@dataclass(frozen=True)
class Step:
    """``k1`` jumping from one factor to another at a place.

    Parameters
    ----------
    factor_before, factor_after : float
        Factor on ``k1`` before and after ``x_step_m``.
    x_step_m : float
        Place of the step (m from the run-up start).
    travel_speed_m_s : float
        Travel speed (m/s).
    edge_m : float
        Width of a raised-cosine edge (m); 0 for a sharp step.
    """

    factor_before: float
    factor_after: float
    x_step_m: float
    travel_speed_m_s: float
    edge_m: float = 0.0

    def __post_init__(self) -> None:
        _check_speed(self.travel_speed_m_s)
        if not (self.factor_before > 0 and self.factor_after > 0) or self.edge_m < 0:
            raise ValueError("step factors must be > 0 and its edge width >= 0")

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        x = self.travel_speed_m_s * np.asarray(t_s, dtype=float)
        e = _edge(x, self.x_step_m, self.edge_m)
        return self.factor_before + (self.factor_after - self.factor_before) * e

    def as_dict(self) -> dict:
        return {"kind": "step", **asdict(self)}


@dataclass(frozen=True)
class SoftSpot:
    """A patch of softer (or, with a negative depth, stiffer) soil.

    Parameters
    ----------
    depth : float
        Relative drop of ``k1`` inside the spot (0.4 is -40 %), below 1.
    length_m : float
        Length of the spot along the lane at half depth (m).
    centre_m : float
        Its centre (m from the run-up start).
    travel_speed_m_s : float
        Travel speed (m/s).
    edge_m : float
        Width of each raised-cosine edge (m), at most ``length_m``; 0 for sharp edges.
    """

    depth: float
    length_m: float
    centre_m: float
    travel_speed_m_s: float
    edge_m: float = 0.0

    def __post_init__(self) -> None:
        _check_speed(self.travel_speed_m_s)
        if not self.depth < 1 or not self.length_m > 0:
            raise ValueError(f"soft spot depth {self.depth} must be < 1 and its length "
                             f"{self.length_m} m > 0")
        if not 0 <= self.edge_m <= self.length_m:
            raise ValueError(f"soft spot edge {self.edge_m} m: must be 0 to its length")

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        x = self.travel_speed_m_s * np.asarray(t_s, dtype=float)
        half = 0.5 * self.length_m
        inside = (_edge(x, self.centre_m - half, self.edge_m)
                  - _edge(x, self.centre_m + half, self.edge_m))
        return 1.0 - self.depth * inside

    def as_dict(self) -> dict:
        return {"kind": "soft_spot", **asdict(self)}


#: Cosines summed in a random field: enough that its distribution is close to
#: Gaussian (the sum's kurtosis excess falls as 1/n) at negligible cost.
RANDOM_FIELD_TERMS = 256


@dataclass(frozen=True)
class RandomField:
    """A stationary log-normal random ``k1`` along the lane, seeded.

    ``factor = exp(sigma g(x) - sigma^2 / 2)`` with ``g`` a unit-variance
    Gaussian field of correlation ``exp(-dx^2 / (2 L^2))``, ``L`` the
    correlation length; ``g`` is a sum of cosines with wavenumbers drawn from
    that correlation's spectrum (normal, standard deviation ``1/L``), so it is
    defined and smooth at every distance and costs no grid.

    Parameters
    ----------
    log_std : float
        ``sigma``, the standard deviation of ``ln k1`` (0.1 is about 10 %).
    correlation_length_m : float
        ``L`` (m).
    travel_speed_m_s : float
        Travel speed (m/s).
    seed : int
        Seed of the field's own generator (independent of the log's).
    """

    log_std: float
    correlation_length_m: float
    travel_speed_m_s: float
    seed: int

    def __post_init__(self) -> None:
        _check_speed(self.travel_speed_m_s)
        if not (self.log_std >= 0 and self.correlation_length_m > 0):
            raise ValueError("random field needs log_std >= 0 and correlation_length_m > 0")

    def _terms(self) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.Generator(np.random.PCG64(self.seed))
        k = rng.standard_normal(RANDOM_FIELD_TERMS) / self.correlation_length_m
        phase = rng.uniform(0.0, 2.0 * np.pi, RANDOM_FIELD_TERMS)
        return k, phase

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        x = self.travel_speed_m_s * np.atleast_1d(np.asarray(t_s, dtype=float))
        k, phase = self._terms()
        g = np.sqrt(2.0 / RANDOM_FIELD_TERMS) * np.cos(np.outer(x, k) + phase).sum(axis=1)
        s = self.log_std
        out = np.exp(s * g - 0.5 * s * s)
        return out.reshape(np.shape(t_s))

    def as_dict(self) -> dict:
        return {"kind": "random_field", **asdict(self)}


def describe_factor(factor) -> dict | None:
    """The factor's description for the truth, ``None`` for homogeneous soil."""
    if factor is None:
        return None
    if hasattr(factor, "as_dict"):
        return factor.as_dict()
    return {"kind": "callable", "name": getattr(factor, "__name__", type(factor).__name__)}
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

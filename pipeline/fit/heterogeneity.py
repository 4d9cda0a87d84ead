"""Soil varying along the lane: the heterogeneity test of a stiffness track.

A track's points (every 0.1 s) are the order tracker's Gaussian low-pass
(``sigma_t`` 0.118 s) of the drum's response, so their noise is correlated
over about 0.3 s (their resolution) and nearly independent 0.5 s apart.
Soil whose stiffness varies along the lane over metres varies over seconds.
The test compares the two from the track alone:

- the variance of ``log k1`` about its median over the pass, ``V``: the
  noise and the soil's variation together. A trend along the pass is a
  variation along the lane and counts (no trend is removed);
- the track's own short-lag noise, ``N``: half the mean squared difference
  of points :data:`NOISE_LAG_S` apart (pairs whose both points have a
  value), in which the noise is nearly independent and a variation
  correlated over seconds hardly enters (a field of Gaussian correlation
  time ``tau`` adds ``1 - exp(-lag^2 / (2 tau^2))`` of its variance: 4 % at
  1.8 s);
- the ratio ``h = sqrt(V / N)``, ``k1_track_heterogeneity``: about 1 on even
  soil, whatever the noise's level; soil varying by an RMS of ``s`` (log) on
  a track of noise ``sigma`` gives about ``sqrt(1 + s^2 / sigma^2)``.

On even soil ``log h`` spreads as ``sqrt(NULL_SPREAD^2 / n_eff +
NULL_DRIFT^2)``, ``n_eff`` the track's independent stretches (its points
with a value times their spacing over its resolution). The first term is
the noise's: for Gaussian noise of the track's correlation the variances'
errors give ``Var(V/N) = 1 / n_eff`` to first order, a spread of 0.5 for
``log h``. The second is what no length of track averages away: the track's
own slow wander on even soil (a part of its noise correlated over seconds,
seen on some logs of the independent simulator). The threshold for a stated
false-alarm rate ``alpha`` is ``h* = exp(z_(1-alpha) sqrt(NULL_SPREAD^2 /
n_eff + NULL_DRIFT^2))``, both spreads fitted to ``(log h)^2`` against
``1 / n_eff`` on the even-soil passes of a calibration batch of the
independent simulator (``benchmarks/heterogeneity_calibration.py``). The
points flagged ``lifted`` or ``invalid`` (no value) are left out of both
variances and out of ``n_eff``; a track with fewer than
:data:`MIN_NOISE_PAIRS` pairs gets no test.

Examples
--------
>>> import numpy as np
>>> from pipeline.fit.heterogeneity import heterogeneity_test
>>> rng = np.random.default_rng(1)
>>> t = np.arange(300) * 0.1
>>> even = 2e7 * np.exp(0.01 * rng.standard_normal(300))
>>> het = heterogeneity_test(t, even, resolution_s=0.28)
>>> bool(het.varies), round(het.n_eff)
(False, 107)
>>> varying = even * np.exp(0.05 * np.sin(2 * np.pi * t / 12.0))
>>> bool(heterogeneity_test(t, varying, resolution_s=0.28).varies)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm

#: Lag of the short-lag noise (s): the track's noise is nearly independent
#: at it (correlation about 0.01 for the tracker's Gaussian low-pass).
NOISE_LAG_S = 0.5
#: Stated false-alarm rate of the test on even soil (per pass).
FALSE_ALARM_RATE = 0.01
#: Spread of ``sqrt(n_eff) log h`` on even soil from the noise: 0.5 in theory
#: (Gaussian noise of the track's correlation); the value set here is fitted
#: on the calibration batch's even-soil passes
#: (``benchmarks/heterogeneity_calibration.md``).
NULL_SPREAD = 0.45
#: Spread of ``log h`` on even soil that does not fall with ``n_eff`` (the
#: track's slow wander): the least at which no more than the stated rate of
#: the calibration batches' even-soil passes exceed the threshold (the
#: least-squares fit's 0.019 leaves 4 % of them above it, the wander being in
#: a few logs, not in every pass).
NULL_DRIFT = 0.065
#: Fewest point pairs at the lag for a test (3 s of points).
MIN_NOISE_PAIRS = 30


@dataclass(frozen=True)
class Heterogeneity:
    """The heterogeneity test of one track.

    Attributes
    ----------
    ratio : float
        ``h = sqrt(V / N)``: the RMS of ``log k1`` about its median over the
        RMS of its short-lag noise (dimensionless; about 1 on even soil);
        NaN without a test.
    noise_rel_std : float
        The short-lag noise ``sqrt(N)``, 1-sigma of ``log k1`` per point.
    n_eff : float
        Independent stretches of the track: points with a value times their
        spacing over the resolution.
    threshold : float
        ``h*`` at :data:`FALSE_ALARM_RATE` for this ``n_eff``.
    """

    ratio: float
    noise_rel_std: float
    n_eff: float
    threshold: float

    @property
    def varies(self) -> bool:
        """Whether the soil varies along the lane (``ratio > threshold``)."""
        return bool(self.ratio > self.threshold)


def threshold(n_eff: float, alpha: float = FALSE_ALARM_RATE,
              spread: float = NULL_SPREAD, drift: float = NULL_DRIFT) -> float:
    """The ratio ``h*`` an even-soil track exceeds with probability ``alpha``.

    Parameters
    ----------
    n_eff : float
        Independent stretches of the track (dimensionless, > 0).
    alpha : float
        False-alarm rate per pass.
    spread : float
        Spread of ``sqrt(n_eff) log h`` on even soil from the noise.
    drift : float
        Spread of ``log h`` on even soil that does not fall with ``n_eff``.

    Returns
    -------
    float
        ``exp(z_(1-alpha) sqrt(spread^2 / n_eff + drift^2))``; NaN for
        ``n_eff <= 0``.
    """
    if not n_eff > 0:
        return math.nan
    return float(math.exp(norm.isf(alpha) * math.sqrt(spread**2 / n_eff + drift**2)))


def short_lag_noise(logk: np.ndarray, lag: int) -> tuple[float, int]:
    """Half the mean squared difference of ``logk`` (NaN: no value) over the
    pairs ``lag`` points apart that both have a value, and their count."""
    d = logk[lag:] - logk[:-lag] if 0 < lag < logk.size else np.empty(0)
    d = d[np.isfinite(d)]
    return (0.5 * float(np.mean(d * d)) if d.size else math.nan), int(d.size)


def heterogeneity_test(t_s: np.ndarray, k1_n_per_m: np.ndarray, resolution_s: float,
                       alpha: float = FALSE_ALARM_RATE, spread: float = NULL_SPREAD,
                       drift: float = NULL_DRIFT) -> Heterogeneity:
    """The heterogeneity test of a stiffness track.

    Parameters
    ----------
    t_s : ndarray (n,)
        Point times (s), evenly spaced.
    k1_n_per_m : ndarray (n,)
        The track's ``k1`` (N/m); NaN where a point has no value (``lifted``,
        ``invalid``).
    resolution_s : float
        Time over which one point averages the response (s).
    alpha, spread, drift : float
        The threshold's false-alarm rate per pass and null spreads
        (:func:`threshold`).

    Returns
    -------
    Heterogeneity
        Its ratio, noise, ``n_eff`` and threshold; NaN ratio and threshold
        with fewer than :data:`MIN_NOISE_PAIRS` pairs.
    """
    t = np.asarray(t_s, float)
    k = np.asarray(k1_n_per_m, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        logk = np.where(np.isfinite(k) & (k > 0), np.log(k), np.nan)
    have = np.isfinite(logk)
    step = float(np.median(np.diff(t))) if t.size > 1 else math.nan
    if not step > 0:
        return Heterogeneity(math.nan, math.nan, 0.0, math.nan)
    noise, pairs = short_lag_noise(logk, max(1, int(round(NOISE_LAG_S / step))))
    n_eff = float(np.count_nonzero(have) * step / max(resolution_s, step))
    if pairs < MIN_NOISE_PAIRS or not noise > 0:
        return Heterogeneity(math.nan, math.sqrt(noise) if noise >= 0 else math.nan, n_eff,
                             math.nan)
    var = float(np.mean((logk[have] - np.median(logk[have])) ** 2))
    return Heterogeneity(math.sqrt(var / noise), math.sqrt(noise), n_eff,
                         threshold(n_eff, alpha, spread, drift))

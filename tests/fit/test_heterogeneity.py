"""The heterogeneity test (:mod:`pipeline.fit.heterogeneity`) against analytic
truth: tracks of Gaussian noise with the tracker's correlation (white noise
through the Gaussian low-pass of ``sigma_t`` 0.118 s, sampled every 0.1 s),
with and without a variation correlated over seconds added."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from pipeline.fit import heterogeneity as het

SIGMA_T = 0.118
FS = 100.0  # the fine grid of the synthetic tracker (Hz)
STEP = 0.1
RESOLUTION = 2.3548 * SIGMA_T


def noise_tracks(rng, reps: int, n: int, sigma: float) -> np.ndarray:
    """``reps`` tracks of ``n`` points of ``log k1`` noise, 1-sigma ``sigma``
    per point, correlated as the tracker's low-pass makes them."""
    pad = int(6 * SIGMA_T * FS)
    w = rng.standard_normal((reps, int(n * STEP * FS) + 2 * pad))
    y = gaussian_filter1d(w, SIGMA_T * FS, axis=1)[:, pad:-pad:int(STEP * FS)][:, :n]
    return sigma * y / math.sqrt(1.0 / (2.0 * math.sqrt(math.pi) * SIGMA_T * FS))


def field(rng, reps: int, n: int, rms: float, corr_s: float) -> np.ndarray:
    """A Gaussian process of Gaussian correlation time ``corr_s`` (64 random
    cosines, as the independent simulator draws its soil), log-RMS ``rms``."""
    t = np.arange(n) * STEP
    w = rng.standard_normal((reps, 64)) / corr_s
    ph = rng.uniform(0.0, 2.0 * np.pi, (reps, 64))
    return rms * math.sqrt(2.0 / 64) * np.cos(t[None, :, None] * w[:, None, :]
                                              + ph[:, None, :]).sum(axis=-1)


#: the null spreads of this noise in theory (module notes), not the pipeline's
#: calibrated ones: its tracks' noise is whiter than the tracker's low-pass alone
THEORY = {"spread": 0.5, "drift": 0.0}


def calls(logk: np.ndarray, alpha: float = het.FALSE_ALARM_RATE) -> np.ndarray:
    t = np.arange(logk.shape[1]) * STEP
    return np.array([het.heterogeneity_test(t, 2e7 * np.exp(y), RESOLUTION, alpha,
                                            **THEORY).varies for y in logk])


def test_synthetic_noise_has_the_stated_sigma():
    y = noise_tracks(np.random.default_rng(0), 200, 300, 0.01)
    assert np.std(y) == pytest.approx(0.01, rel=0.03)
    # neighbours correlated (the low-pass), points 0.5 s apart nearly independent
    r1 = np.mean(y[:, 1:] * y[:, :-1]) / np.var(y)
    r5 = np.mean(y[:, 5:] * y[:, :-5]) / np.var(y)
    assert r1 > 0.7 and abs(r5) < 0.03


@pytest.mark.parametrize("n", [40, 150, 500])
@pytest.mark.parametrize("alpha", [0.01, 0.05])
def test_false_alarms_on_noise_near_the_stated_rate(n, alpha):
    """On even soil the false-alarm rate is near ``alpha`` at every length of
    track (``n_eff`` 14 to 180), whatever the noise's level (measured: 1.3 to
    1.9 % at 1 %, 4.3 to 7.4 % at 5 %: the ratio's tail is a little heavier
    than the normal one, and noise correlated 0.01 at the lag lowers ``N``)."""
    rng = np.random.default_rng(n)
    y = np.concatenate([noise_tracks(rng, 1500, n, 0.002), noise_tracks(rng, 1500, n, 0.03)])
    rate = calls(y, alpha).mean()
    n_eff = n * STEP / RESOLUTION
    print(f"\nn_eff {n_eff:.0f}, alpha {alpha}: false alarms {100 * rate:.2f} %")
    assert 0.3 * alpha <= rate <= 2.0 * alpha


def test_ratio_is_the_variance_ratio_of_analytic_truth():
    """Soil varying by an RMS ``s`` on noise ``sigma``: ``h^2`` about
    ``1 + s^2 / sigma^2`` (here the variation is a fixed sine, its RMS known;
    its slow change hardly enters the short-lag noise)."""
    rng = np.random.default_rng(3)
    n, sigma = 600, 0.01
    t = np.arange(n) * STEP
    for s in (0.005, 0.01, 0.03):
        var = s * math.sqrt(2.0) * np.sin(2 * np.pi * t / 15.0)
        h2 = [het.heterogeneity_test(t, np.exp(y + var), RESOLUTION).ratio ** 2
              for y in noise_tracks(rng, 200, n, sigma)]
        leak = 1.0 - math.cos(2 * np.pi * het.NOISE_LAG_S / 15.0)  # the sine in the lag
        want = (1.0 + s**2 / sigma**2) / (1.0 + leak * s**2 / sigma**2)
        assert np.mean(h2) == pytest.approx(want, rel=0.05)


@pytest.mark.parametrize("corr_s", [1.8, 6.0, 18.0])
def test_detects_a_correlated_variation(corr_s):
    """A field of Gaussian correlation 1.8-18 s of RMS twice the point noise
    over 60 s of track (600 points): found in at least 90 % of the tracks."""
    rng = np.random.default_rng(int(corr_s * 10))
    n, sigma = 600, 0.005
    y = noise_tracks(rng, 300, n, sigma) + field(rng, 300, n, 2 * sigma, corr_s)
    power = calls(y).mean()
    print(f"\ncorrelation {corr_s} s: power {100 * power:.1f} %")
    assert power >= 0.9


def test_gaps_are_left_out():
    """Points without a value (lifted, invalid) are out of both variances and
    of ``n_eff``; the rest of the track gives the same test."""
    rng = np.random.default_rng(5)
    y = noise_tracks(rng, 1, 400, 0.01)[0] + 0.02 * np.sin(np.arange(400) * STEP / 3.0)
    t = np.arange(400) * STEP
    k = 2e7 * np.exp(y)
    whole = het.heterogeneity_test(t, k, RESOLUTION, **THEORY)
    gappy = k.copy()
    gappy[100:130] = np.nan  # 3 s lifted
    gappy[250] = np.nan
    got = het.heterogeneity_test(t, gappy, RESOLUTION, **THEORY)
    assert got.n_eff == pytest.approx(whole.n_eff * 369 / 400)
    assert got.ratio == pytest.approx(whole.ratio, rel=0.1)
    assert got.varies and whole.varies


def test_too_short_a_track_gets_no_test():
    t = np.arange(30) * STEP  # 25 pairs at 0.5 s
    got = het.heterogeneity_test(t, 2e7 * np.exp(0.1 * np.sin(t)), RESOLUTION)
    assert math.isnan(got.ratio) and not got.varies


def test_threshold_falls_with_the_independent_stretches():
    th = [het.threshold(n) for n in (5, 30, 100, 1000)]
    assert all(a > b > 1.0 for a, b in zip(th, th[1:], strict=False))
    assert het.threshold(100, 0.01, 0.5, 0.0) == pytest.approx(math.exp(2.3263 * 0.05), rel=1e-4)
    assert het.threshold(1e9, 0.01, 0.5, 0.04) == pytest.approx(math.exp(2.3263 * 0.04), rel=1e-3)
    assert math.isnan(het.threshold(0.0))

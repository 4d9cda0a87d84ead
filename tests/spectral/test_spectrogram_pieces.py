"""The spectrogram computed in pieces equals scipy's whole-channel computation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import spectrogram as scipy_spectrogram

from pipeline.recording import FLAG_DROPPED, FLAG_NAN, Channel
from pipeline.spectral import spectrogram
from pipeline.spectral.spectrogram import MIN_VALID


def whole_channel(ch: Channel, window_s=1.0, hop_s=0.5, f_max_hz=250.0):
    """The reference: one scipy call on the whole channel, in float64.

    Valid mean removed, invalid samples zeroed, each frame's density divided
    by its valid fraction, frames below ``MIN_VALID`` valid NaN.
    """
    fs = ch.rate_hz
    nper = max(8, int(round(window_s * fs)))
    hop = max(1, int(round(hop_s * fs)))
    v = np.asarray(ch.values, dtype=float)
    ok = (ch.flags == 0) & np.isfinite(v)
    x = np.where(ok, v - v[ok].mean(), 0.0)
    f, t, sxx = scipy_spectrogram(x, fs=fs, window="hann", nperseg=nper, noverlap=nper - hop,
                                  detrend=False, scaling="density", mode="psd")
    keep = f <= f_max_hz
    starts = np.arange(t.size) * hop
    frac = np.array([ok[s:s + nper].mean() for s in starts])
    db = 10.0 * np.log10(np.maximum(sxx[keep] / frac[None, :], 1e-30)).T
    db[frac < MIN_VALID] = np.nan
    return ch.t0_s + t, f[keep], db


def damaged_channel(n=23_457, fs=1000.0, seed=3):
    """Two tones, an offset, noise, a NaN stretch, a dropped stretch and a clipped sample."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    v = (7.0 + 4.0 * np.sin(2 * np.pi * 31.0 * t) + 0.7 * np.sin(2 * np.pi * 118.3 * t)
         + 0.2 * rng.standard_normal(n)).astype(np.float32)
    flags = np.zeros(n, np.uint8)
    v[5_000:5_300] = np.nan
    flags[5_000:5_300] = FLAG_NAN
    v[12_000:12_050] = np.nan  # a short gap: its frames stay, scaled by their valid part
    flags[12_000:12_050] = FLAG_DROPPED
    flags[17_777] = FLAG_NAN  # a flagged sample keeping a finite value: still left out
    return Channel("frame_rear_accel", 12.5, fs, v, flags)


@pytest.mark.parametrize("piece_samples", [8, 3_000, 7_777, 1 << 20])
def test_pieces_equal_whole_channel(piece_samples):
    ch = damaged_channel()
    t, f, db = whole_channel(ch)
    sg = spectrogram(ch, piece_samples=piece_samples)
    assert sg.psd_db.dtype == np.float32 and sg.psd_db.shape == db.shape
    assert np.array_equal(sg.t_s, t) and np.array_equal(sg.f_hz, f)
    assert np.array_equal(np.isnan(sg.psd_db), np.isnan(db))
    assert np.isnan(db).any() and np.isfinite(db).any()  # both kinds of frame are compared
    # float32 rounding of the dB values is all that may differ
    ok = np.isfinite(db)
    err = np.abs(sg.psd_db[ok].astype(float) - db[ok])
    assert np.all(err <= 4 * np.finfo(np.float32).eps * np.maximum(np.abs(db[ok]), 1.0))


@pytest.mark.parametrize(("fs", "window_s", "hop_s"), [(997.0, 0.8, 0.3), (200.0, 1.0, 1.0),
                                                      (1000.0, 0.25, 0.1)])
def test_other_rates_windows_and_hops(fs, window_s, hop_s):
    rng = np.random.default_rng(int(fs))
    n = 9_001
    v = (np.sin(2 * np.pi * 23.0 * np.arange(n) / fs) + 0.1 * rng.standard_normal(n))
    ch = Channel("drum_accel", 0.0, fs, v.astype(np.float32), np.zeros(n, np.uint8))
    t, f, db = whole_channel(ch, window_s, hop_s)
    sg = spectrogram(ch, window_s, hop_s, piece_samples=2_500)
    assert np.array_equal(sg.t_s, t) and np.array_equal(sg.f_hz, f)
    assert np.allclose(sg.psd_db, db, rtol=4 * np.finfo(np.float32).eps, atol=1e-5)


def test_channel_shorter_than_a_window_and_one_frame():
    short = Channel("drum_accel", 0.0, 1000.0, np.ones(999, np.float32), np.zeros(999, np.uint8))
    assert spectrogram(short).psd_db.shape == (0, 0)
    n = 1_000
    v = np.sin(2 * np.pi * 40.0 * np.arange(n) / 1000.0).astype(np.float32)
    one = Channel("drum_accel", 0.0, 1000.0, v, np.zeros(n, np.uint8))
    t, f, db = whole_channel(one)
    sg = spectrogram(one, piece_samples=10)
    assert sg.psd_db.shape == db.shape == (1, f.size)
    assert np.allclose(sg.psd_db, db, rtol=1e-6, atol=1e-5)


def test_all_invalid_channel_is_all_nan():
    n = 4_000
    ch = Channel("drum_accel", 0.0, 1000.0, np.full(n, np.nan, np.float32),
                 np.full(n, FLAG_DROPPED, np.uint8))
    sg = spectrogram(ch, piece_samples=1_500)
    assert sg.psd_db.shape[0] == 7 and np.isnan(sg.psd_db).all()


@pytest.mark.parametrize("max_frames, piece", [(7, 1 << 20), (7, 3000), (10, 2500), (1000, 4096)])
def test_max_frames_is_a_max_pool_of_the_whole_spectrogram(max_frames, piece):
    ch = damaged_channel()
    t, f, db = whole_channel(ch)
    sp = spectrogram(ch, max_frames=max_frames, piece_samples=piece)
    pool = max(1, -(-t.size // max_frames))
    n_out = -(-t.size // pool)
    assert sp.psd_db.shape == (n_out, f.size) and sp.t_s.size == n_out <= max_frames
    for g in range(n_out):
        grp = slice(g * pool, min(t.size, (g + 1) * pool))
        want = db[grp].max(axis=0)  # a NaN frame makes its group NaN, as the image pools it
        np.testing.assert_allclose(sp.psd_db[g], want, atol=1e-3, equal_nan=True)
        assert sp.t_s[g] == pytest.approx(t[grp].mean())
    # the tone at 31 Hz is still the strongest line of every valid group
    ok = np.isfinite(sp.psd_db).all(axis=1)
    assert ok.any() and np.all(f[np.argmax(sp.psd_db[ok], axis=1)] == 31.0)

"""Envelopes, spectrogram images and the roller sketch."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.outputs.rerun.spectrogram import spectrogram_image
from pipeline.outputs.viewer_data import (
    CHASSIS_HEIGHT_M,
    envelope,
    image_widths,
    nice_factor,
    order1_motion,
    roller_drawing,
    to_pixels,
    zigzag,
)


def test_envelope_in_pieces_with_a_valid_mask_is_exact():
    rng = np.random.default_rng(2)
    v = rng.normal(size=250_003).astype(np.float32)
    valid = np.ones(v.size, bool)
    valid[1000:9000] = False  # a dropped stretch: its bins become gaps
    v[777] = 50.0  # an invalid (clipped) sample must not show
    valid[777] = False
    v[123_456] = -7.5
    whole = envelope(0.0, 1000.0, np.where(valid, v, np.nan), max_points=2000,
                     piece_samples=1 << 30)
    for piece in (997, 4096, 1 << 20):
        t, out, dec = envelope(0.0, 1000.0, v, max_points=2000, valid=valid, piece_samples=piece)
        np.testing.assert_array_equal(t, whole[0])
        np.testing.assert_array_equal(out, whole[1])
    assert np.nanmax(out) < 50.0 and np.nanmin(out) == np.float32(-7.5)
    gap = (t >= 1.25) & (t < 8.75)
    assert gap.any() and np.all(np.isnan(out[gap]))
    t, out, dec = envelope(0.0, 1000.0, v[:50], max_points=2000, valid=valid[:50])
    assert dec == 1 and np.array_equal(out, v[:50].astype(float))


def test_small_signal_is_kept_raw():
    v = np.arange(10.0)
    t, out, dec = envelope(2.0, 100.0, v, max_points=10)
    assert dec == 1 and np.array_equal(out, v)
    np.testing.assert_allclose(t, 2.0 + np.arange(10) / 100.0)


def test_envelope_keeps_extremes_and_bounds_points():
    rng = np.random.default_rng(1)
    v = rng.normal(size=100_000)
    v[12_345] = 9.0  # a spike must survive decimation
    v[50_000:50_100] = np.nan
    t, out, dec = envelope(0.0, 1000.0, v, max_points=1000)
    assert out.size <= 1000 and dec == 200
    assert np.nanmax(out) == 9.0 and np.nanmin(out) == np.nanmin(v[: out.size // 2 * dec])
    assert np.all(np.diff(t) > 0)
    # the spike's bin starts at or before its time and ends after it
    i = int(np.nanargmax(out))
    assert t[i] - 1e-9 <= 12.345 < t[i] + dec / 1000


def test_nice_factor_is_1_2_5_and_fits():
    for amp in (1.3e-3, 2e-4, 7e-5):
        f = nice_factor(amp)
        mant = f / 10 ** np.floor(np.log10(f))
        assert round(mant) in (1, 2, 5)
        assert 0.04 < f * amp <= 0.2 + 1e-12
    assert nice_factor(0.0) == 1.0


def test_spectrogram_image_orientation_crop_and_stretch():
    psd = np.full((50, 20), -100.0)
    psd[:, 15] = 0.0  # a line at 15 Hz
    f = np.arange(20.0)
    img, rows = spectrogram_image(psd, f)
    assert img.shape[0] == 20 and img.shape[1] >= 2.5 * 20 and img.dtype == np.uint8
    bright = img.sum(axis=2).mean(axis=1)
    assert int(np.argmax(bright)) == 20 - 1 - 15  # high frequency near the top
    px = to_pixels([0.0], [15.0], np.linspace(0, 1, 50), rows, img.shape[1])
    assert int(px[0, 1]) == 4
    img2, rows2 = spectrogram_image(psd, f, f_max_hz=16.0)
    assert rows2[-1] == 16.0 and img2.shape[0] == 17
    assert int(np.argmax(img2.sum(axis=2).mean(axis=1))) == 17 - 1 - 15


def test_zigzag_ends_and_roller_geometry():
    p0, p1 = np.array([[0.0, 0.0]]), np.array([[0.0, 1.0]])
    z = zigzag(p0, p1)
    np.testing.assert_allclose(z[0, 0], p0[0])
    np.testing.assert_allclose(z[0, -1], p1[0])
    # pure pitch: front end moves by -a phi, rear by +b phi (u2 = x - a phi, u3 = x + b phi)
    d = roller_drawing(np.zeros(1), np.zeros(1), np.array([1e-3]), np.zeros(1), 1.0, 2.0, 100.0)
    rear, front = d["chassis"][0]
    assert front[1] == pytest.approx(CHASSIS_HEIGHT_M - 0.1)
    assert rear[1] == pytest.approx(CHASSIS_HEIGHT_M + 0.2)
    ecc = d["eccentric"][0]
    assert ecc[1, 1] == pytest.approx(ecc[0, 1])  # theta = 0: horizontal


def test_order1_motion_is_im_a_exp_itheta():
    t = np.linspace(0, 1, 11)
    a = np.full(t.size, 2.0 * np.exp(0.3j))
    theta = 5.0 * t
    np.testing.assert_allclose(order1_motion(t, a, t, theta), 2.0 * np.sin(theta + 0.3))
    assert np.all(order1_motion(t, None, t, theta) == 0)


@pytest.mark.parametrize("n_frames", [3, 40, 1999, 2001, 4000, 9001])
def test_image_widths_hold_every_width_a_frequency_cut_gives(n_frames):
    """The order lines over a spectrogram are sampled per image column before
    the frequency cut is known (:mod:`pipeline.outputs.pass_view`): every
    width the image can take must be among :func:`image_widths`."""
    f = np.linspace(0.0, 500.0, 257)
    psd = np.zeros((n_frames, f.size))
    widths = set(image_widths(n_frames))
    for f_max in (None, 1.0, 12.0, 60.0, 250.0, 499.0):
        img, _ = spectrogram_image(psd, f, f_max)
        assert img.shape[1] in widths, (n_frames, f_max, img.shape[1])

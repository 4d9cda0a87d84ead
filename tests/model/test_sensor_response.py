"""The sensor chain's response against closed forms, and the identity when
nothing is declared."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.signal

from pipeline.model import Machine
from pipeline.model.sensor_response import (
    butterworth_response,
    drum_response,
    drum_sample_filter,
    filter_samples,
    frame_response,
    mount_response,
)

F_HZ = np.array([0.0, 10.0, 25.0, 42.0, 100.0, 250.0, 400.0])


def _declared(**keys):
    return dataclasses.replace(Machine.paper(), **keys)


def test_mount_against_base_excited_sdof():
    # the sensor's absolute acceleration over the base's: (k + i w c) / (k - m w^2 + i w c)
    m, fs, q = 0.05, 250.0, 10.0
    k = m * (2 * math.pi * fs) ** 2
    c = math.sqrt(k * m) / q
    w = 2 * math.pi * F_HZ
    want = (k + 1j * w * c) / (k - m * w**2 + 1j * w * c)
    np.testing.assert_allclose(mount_response(F_HZ, fs, q), want, rtol=1e-12)
    assert abs(mount_response(42.0, fs, q)) == pytest.approx(1.029, abs=5e-4)
    # at resonance |H| = sqrt(1 + Q^2)
    assert abs(mount_response(fs, fs, q)) == pytest.approx(math.sqrt(1 + q * q), rel=1e-12)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 6])
def test_butterworth_against_scipy_and_its_magnitude(order):
    fc = 100.0
    b, a = scipy.signal.butter(order, 2 * math.pi * fc, analog=True)
    _, want = scipy.signal.freqs(b, a, worN=2 * math.pi * F_HZ)
    got = butterworth_response(F_HZ, fc, order)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(np.abs(got) ** 2, 1 / (1 + (F_HZ / fc) ** (2 * order)),
                               rtol=1e-12)


def test_chains_compose_and_frames_see_only_the_lowpass():
    m = _declared(drum_sensor_resonance_hz=250.0, drum_sensor_q=10.0,
                  logger_lowpass_hz=100.0, logger_lowpass_order=4.0)
    np.testing.assert_allclose(drum_response(m, F_HZ), mount_response(F_HZ, 250.0, 10.0)
                               * butterworth_response(F_HZ, 100.0, 4), rtol=1e-14)
    np.testing.assert_allclose(frame_response(m, F_HZ), butterworth_response(F_HZ, 100.0, 4))
    # the low-pass's phase is nearly a delay at low frequency: 2.613 / w_c for order 4
    phase = np.angle(frame_response(m, np.array([5.0])))[0]
    assert -phase / (2 * math.pi * 5.0) == pytest.approx(2.6131 / (2 * math.pi * 100.0),
                                                         rel=0.01)


def test_undeclared_is_the_identity():
    m = Machine.paper()
    assert np.all(drum_response(m, F_HZ) == 1.0)
    assert np.all(frame_response(m, F_HZ) == 1.0)
    assert drum_sample_filter(m, 1000.0) is None
    # half a part is not a declaration
    half = _declared(drum_sensor_resonance_hz=250.0, logger_lowpass_order=4.0)
    assert np.all(drum_response(half, F_HZ) == 1.0)


def test_filtered_samples_read_the_response_in_steady_state():
    m = _declared(drum_sensor_resonance_hz=250.0, drum_sensor_q=10.0,
                  logger_lowpass_hz=100.0, logger_lowpass_order=4.0)
    rate = 1000.0
    t = np.arange(4000) / rate
    f = 42.0
    y = drum_sample_filter(m, rate)(np.sin(2 * np.pi * f * t))
    late = t > 1.0
    # y = Im(H exp(i w t))
    z = np.exp(1j * 2 * np.pi * f * t[late])
    a = np.linalg.lstsq(np.stack([z.imag, z.real], 1), y[late], rcond=None)[0]
    h = drum_response(m, f)
    assert a[0] + 1j * a[1] == pytest.approx(complex(h), abs=1e-6)
    # a filter at rest before the first sample: the tail of a signal that
    # stops short at the last sample does not wrap round onto the start
    onset = np.clip((t - 2.0) / 0.5, 0.0, 1.0)
    x = np.sin(2 * np.pi * f * t) * np.sin(0.5 * np.pi * onset) ** 2
    y = filter_samples(x, rate, lambda ff: butterworth_response(ff, 100.0, 4), 0.1)
    assert np.abs(y[t < 1.5]).max() < 1e-8

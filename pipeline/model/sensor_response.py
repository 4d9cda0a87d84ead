"""The accelerometers' own frequency response, as the machine file declares it.

An accelerometer on a bracket that resonates reads, of the drum's
acceleration ``a``, the absolute acceleration of a base-excited single degree
of freedom (resonance ``f_s``, quality factor ``Q``)::

    H_m(f) = (f_s^2 + i f f_s / Q) / (f_s^2 - f^2 + i f f_s / Q)

(``+3 %`` of amplitude at 42 Hz for a 250 Hz bracket). A logger's anti-alias
filter, an analog Butterworth low-pass of order ``n`` at ``f_c``, multiplies
every accelerometer by::

    H_b(f) = 1 / prod_k (i f / f_c - p_k),  p_k = exp(i pi (2 k + n - 1) / (2 n)),

``k = 1 .. n`` (the left-half-plane poles on the unit circle). The drum
sensor's chain is ``H_m H_b``, a frame sensor's ``H_b``; an undeclared part is
1. The convention is the pipeline's: a signal ``Im(A exp(i theta))`` reads
``Im(H A exp(i theta))``, i.e. ``s = 2 pi i f``.

Machine keys (contract v3): ``drum_sensor_resonance_hz`` with
``drum_sensor_q``, ``logger_lowpass_hz`` with ``logger_lowpass_order``; a part
is declared when both its keys are (NaN: not declared).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .machine import Machine

#: Impulse-response decay, in the slowest time constant, that the zero
#: padding of :func:`filter_samples` leaves room for (``exp(-12)``).
DECAY_TIME_CONSTANTS = 12.0


def mount_response(f_hz, resonance_hz: float, q: float) -> np.ndarray:
    """Complex response of a resonant mount (base-excited SDOF, absolute acceleration).

    Parameters
    ----------
    f_hz : array_like
        Frequencies (Hz).
    resonance_hz : float
        The mount's undamped resonance ``f_s`` (Hz).
    q : float
        Its quality factor (``1 / (2 zeta)``).

    Returns
    -------
    ndarray, complex
        ``H_m(f)`` (dimensionless), 1 at 0 Hz.

    Examples
    --------
    >>> import numpy as np
    >>> h = mount_response(np.array([0.0, 42.0, 250.0]), 250.0, 10.0)
    >>> np.round(np.abs(h), 3)
    array([ 1.   ,  1.029, 10.05 ])
    """
    f = np.asarray(f_hz, float)
    damp = 1j * f * resonance_hz / q
    return (resonance_hz**2 + damp) / (resonance_hz**2 - f**2 + damp)


def butterworth_poles(order: int) -> np.ndarray:
    """Poles of the normalized analog Butterworth low-pass (``-3 dB`` at 1 rad/s).

    Examples
    --------
    >>> np.round(butterworth_poles(2), 4)
    array([-0.7071+0.7071j, -0.7071-0.7071j])
    """
    k = np.arange(1, int(order) + 1)
    return np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))


def butterworth_response(f_hz, cutoff_hz: float, order: int) -> np.ndarray:
    """Complex response of an analog Butterworth low-pass.

    Parameters
    ----------
    f_hz : array_like
        Frequencies (Hz).
    cutoff_hz : float
        The ``-3 dB`` frequency ``f_c`` (Hz).
    order : int
        The filter's order ``n``.

    Returns
    -------
    ndarray, complex
        ``H_b(f)``, with ``|H_b|^2 = 1 / (1 + (f / f_c)^(2 n))``.

    Examples
    --------
    >>> h = butterworth_response(np.array([0.0, 100.0]), 100.0, 4)
    >>> np.round(np.abs(h), 4)
    array([1.    , 0.7071])
    """
    s = 1j * np.asarray(f_hz, float)[..., None] / cutoff_hz
    return 1.0 / np.prod(s - butterworth_poles(order), axis=-1)


def _declared(*values: float) -> bool:
    return all(math.isfinite(float(v)) for v in values)


def mount_declared(machine: Machine) -> bool:
    """The drum sensor's mount resonance and its Q are both declared."""
    return _declared(machine.drum_sensor_resonance_hz, machine.drum_sensor_q)


def lowpass_declared(machine: Machine) -> bool:
    """The logger's low-pass frequency and order are both declared."""
    return _declared(machine.logger_lowpass_hz, machine.logger_lowpass_order)


def _lowpass(machine: Machine, f: np.ndarray) -> np.ndarray:
    if not lowpass_declared(machine):
        return np.ones(f.shape, complex)
    return butterworth_response(f, machine.logger_lowpass_hz,
                                int(round(machine.logger_lowpass_order)))


def drum_response(machine: Machine, f_hz) -> np.ndarray:
    """The drum accelerometer's chain (mount and logger low-pass) at ``f_hz``.

    Parameters
    ----------
    machine : Machine
        Its ``drum_sensor_*`` and ``logger_lowpass_*`` keys; undeclared parts are 1.
    f_hz : array_like
        Frequencies (Hz).

    Returns
    -------
    ndarray, complex
        Measured over true drum acceleration; exactly 1 where nothing is declared.

    Examples
    --------
    >>> from dataclasses import replace
    >>> m = replace(Machine.paper(), drum_sensor_resonance_hz=250.0, drum_sensor_q=10.0)
    >>> round(float(abs(drum_response(m, 42.0))), 4)
    1.029
    >>> complex(drum_response(Machine.paper(), 42.0))
    (1+0j)
    """
    f = np.asarray(f_hz, float)
    h = _lowpass(machine, f)
    if mount_declared(machine):
        h = h * mount_response(f, machine.drum_sensor_resonance_hz, machine.drum_sensor_q)
    return h


def frame_response(machine: Machine, f_hz) -> np.ndarray:
    """A frame accelerometer's chain (the logger's low-pass alone) at ``f_hz``.

    Examples
    --------
    >>> from dataclasses import replace
    >>> m = replace(Machine.paper(), logger_lowpass_hz=100.0, logger_lowpass_order=4.0)
    >>> round(float(np.degrees(np.angle(frame_response(m, 42.0)))), 1)
    -64.6
    """
    return _lowpass(machine, np.asarray(f_hz, float))


def drum_chain_declared(machine: Machine | None) -> bool:
    """Any part of the drum sensor's chain is declared."""
    return machine is not None and (mount_declared(machine) or lowpass_declared(machine))


def _slowest_time_constant_s(machine: Machine) -> float:
    tau = 0.0
    if mount_declared(machine):
        tau = max(tau, 2.0 * machine.drum_sensor_q / (2 * np.pi * machine.drum_sensor_resonance_hz))
    if lowpass_declared(machine):
        n = int(round(machine.logger_lowpass_order))
        # the pole nearest the axis sets the decay
        tau = max(tau, 1.0 / (2 * np.pi * machine.logger_lowpass_hz
                              * float(-np.max(butterworth_poles(n).real))))
    return tau


def filter_samples(values: np.ndarray, rate_hz: float,
                   response: Callable[[np.ndarray], np.ndarray],
                   decay_s: float = 0.0) -> np.ndarray:
    """A sampled signal through a filter given by its analog response.

    The response is applied at the FFT's frequencies, exact at every one of
    them below Nyquist (no bilinear warping, so a bracket above the log's
    Nyquist frequency still acts right on the excitation's orders); the
    signal is zero-padded by ``decay_s`` so the filter's tail does not wrap
    round onto its start: the output is the causal response of a filter at
    rest before the first sample.

    Parameters
    ----------
    values : ndarray (n,)
        Samples (any unit).
    rate_hz : float
        Sample rate (Hz).
    response : callable
        ``H(f_hz)``, complex, with ``H(0)`` real.
    decay_s : float, optional
        Length of the impulse response to leave room for (s).

    Returns
    -------
    ndarray (n,)
        The filtered samples.

    Examples
    --------
    >>> t = np.arange(2000) / 1000.0
    >>> y = filter_samples(np.sin(2 * np.pi * 42.0 * t), 1000.0,
    ...                    lambda f: mount_response(f, 250.0, 10.0), 0.2)
    >>> round(float(np.max(np.abs(y[1000:]))), 3)
    1.029
    """
    x = np.asarray(values, float)
    n = x.size
    pad = int(np.ceil(decay_s * rate_hz))
    m = 1 << int(np.ceil(np.log2(max(n + pad, 2))))
    spec = np.fft.rfft(x, m)
    f = np.fft.rfftfreq(m, 1.0 / rate_hz)
    return np.fft.irfft(spec * response(f), m)[:n]


def drum_sample_filter(machine: Machine | None,
                       rate_hz: float) -> Callable[[np.ndarray], np.ndarray] | None:
    """Samples of the true drum acceleration to what the declared sensor chain
    reads (:func:`filter_samples` with :func:`drum_response`); None when
    nothing is declared, so that callers leave their arithmetic untouched.

    Examples
    --------
    >>> drum_sample_filter(Machine.paper(), 1000.0) is None
    True
    """
    if not drum_chain_declared(machine):
        return None
    decay = DECAY_TIME_CONSTANTS * _slowest_time_constant_s(machine)

    def apply(values: np.ndarray) -> np.ndarray:
        return filter_samples(values, rate_hz, lambda f: drum_response(machine, f), decay)

    return apply

"""What the ``k1`` fit compares, for drawing: measured and simulated order-1 envelopes.

The fit (:mod:`pipeline.fit.timefit`) drives the model with the tracked
excitation in time and compares the order-1 envelope of the simulated drum
acceleration with that of the measured one. The steady-state response curve at
the fitted ``k1`` is not what it compares: on a sweep lasting about a second the
drum's envelope lags the steady state, so its peak sits lower and off to the
side. Here both envelopes are made at the fit's parameters, with its own
operator (:class:`pipeline.fit.envelope.FrameEnvelope`), simulator
(:func:`pipeline.fit.drum_model.simulate_drum_accel`), lead and speed floor,
at the frames of the measured response curves, from the recording's own drum
channel whatever its length, and given as displacement amplitudes
(``|A| / omega^2``, the unit of the response curves). The chain runs this as
the pass's ``envelopes`` stage, so the report and the viewer draw what the
fit compared and no output simulates.

Numbers for display only: nothing here feeds a table column.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.sensor_response import drum_sample_filter
from ..results.fit import SweepEnvelopes
from .drum_model import simulate_drum_accel
from .envelope import FrameEnvelope
from .problem import LEAD_S  # the simulation's lead before a sweep, as the fit has it
from .timefit import MIN_OMEGA_FRACTION, MIN_OMEGA_RAD_S  # the frames the fit leaves out

#: Span past the sweep's last frame (s): the low-pass kernel's reach.
TAIL_S = 0.15
#: Frames per sweep drawn (at most): enough for a smooth line.
MAX_FRAMES = 400


def _finite(row: dict, key: str) -> float:
    try:
        v = float(row.get(key))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan
    return v


def _grid(t_lo: float, t_hi: float, drum) -> tuple[np.ndarray, np.ndarray | None]:
    """Sample times of the span, and the measured drum values there (NaN where
    invalid; None without a drum channel)."""
    if drum is None or drum.values.size < 16:
        return np.arange(t_lo, t_hi, 1e-3), None  # 1 kHz: the rate of most loggers
    # the channel's sample times around the span, then exactly the span's
    i0 = max(drum.index_of(t_lo) - 2, 0)
    i1 = min(drum.index_of(t_hi) + 2, drum.values.size)
    t = drum.t0_s + np.arange(i0, i1) / drum.rate_hz
    v = np.where(drum.valid[i0:i1], drum.values[i0:i1], np.nan).astype(float)
    sel = (t >= t_lo) & (t < t_hi)
    return t[sel], v[sel]


def _sweep(machine, window, e, curve, drum, k1: float, c1: float,
           tau: float, omega_min: float, scale: float = 1.0) -> SweepEnvelopes | None:
    t_lo = max(float(curve.t_s[0]) - LEAD_S, float(e.t_s[0]), window.t_start_s)
    t_hi = min(float(curve.t_s[-1]) + TAIL_S, float(e.t_s[-1]))
    t, values = _grid(t_lo, t_hi, drum)
    if t.size < 32:
        return None
    dt = float(np.median(np.diff(t)))
    th, w = e.theta_at(t), e.omega_at(t)
    dw = np.interp(t, e.t_s, e.domega_rad_s2)
    # the fit's time-base correction: the model is driven at t + tau
    th, w = th + w * tau + 0.5 * dw * tau**2, w + dw * tau
    step = max(1, curve.t_s.size // MAX_FRAMES)
    t_f = np.asarray(curve.t_s[::step], float)
    idx = np.clip(np.searchsorted(t, t_f), 0, t.size - 1)
    valid = np.ones(t.size, bool) if values is None else np.isfinite(values)
    op = FrameEnvelope(valid, 1.0 / dt, th, idx)
    sim = simulate_drum_accel(machine, k1, c1, th, w, dw, dt)
    sensor = drum_sample_filter(machine, 1.0 / dt)  # as the fit compares it
    sim = sim if sensor is None else sensor(sim)
    w_f = e.omega_at(t[idx])
    to_m = 1.0 / np.where(w_f >= omega_min, w_f, np.nan) ** 2
    measured = None
    if values is not None:
        measured = op.magnitude(np.where(valid, values, 0.0)) * to_m
    return SweepEnvelopes(curve.direction, t[idx], w_f, measured,
                          scale * op.magnitude(sim) * to_m)


def compared_envelopes(recording, window, excitation, curves, result
                       ) -> tuple[SweepEnvelopes, ...]:
    """The fit's comparison for one pass, sweep by sweep; empty when the pass has no
    reported ``k1`` (nothing was fitted, or the fit's number is not the pass's)
    or no excitation.

    Parameters
    ----------
    recording : Recording
        Its machine and its drum channel (``drum_accel``; the simulated envelope
        alone without one).
    window : PassWindow
    excitation : Excitation or None
    curves : sequence of ResponseCurve
        The sweeps' measured response curves (their frames are drawn).
    result : PassResult
        The fit's parameters (``k1``, ``c1``, the lag correction, the drum scale).

    Never raises: a display aid is not worth a pass.
    """
    row = result.row
    k1, c1 = _finite(row, "k1_n_per_m"), _finite(row, "c1_ns_per_m")
    if not (math.isfinite(k1) and k1 > 0) or excitation is None or not curves:
        return ()
    if not math.isfinite(c1) or c1 < 0 or recording.machine is None:
        return ()
    tau = _finite(row, "lag_correction_s")
    tau = tau if math.isfinite(tau) else 0.0
    # the fit's amplitude scale (drum gain, m0r against the machine file)
    scale = _finite(row, "drum_scale")
    scale = scale if math.isfinite(scale) and scale > 0 else 1.0
    drum = recording.channels.get("drum_accel")
    try:
        wn3 = _finite(row, "omega_n3_rad_s")
        omega_min = max(MIN_OMEGA_RAD_S, MIN_OMEGA_FRACTION * wn3 if math.isfinite(wn3) else 0.0)
        out = [_sweep(recording.machine, window, excitation, c, drum, k1, c1, tau, omega_min,
                      scale) for c in curves if c.t_s.size > 8]
    except Exception:  # noqa: BLE001 - the figure falls back to the measured curves
        return ()
    return tuple(s for s in out if s is not None)

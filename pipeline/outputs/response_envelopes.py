"""What the ``k1`` fit compares, for drawing: measured and simulated order-1 envelopes.

The fit (:mod:`pipeline.fit.timefit`) drives the model with the tracked
excitation in time and compares the order-1 envelope of the simulated drum
acceleration with that of the measured one. The steady-state response curve at
the fitted ``k1`` is not what it compares: on a sweep lasting about a second the
drum's envelope lags the steady state, so its peak sits lower and off to the
side. Here both envelopes are rebuilt for the report and the viewer with the
fit's own public operator (:class:`pipeline.fit.envelope.FrameEnvelope`) and
simulator (:func:`pipeline.fit.drum_model.simulate_drum_accel`), at the frames
of the measured response curves, and given as displacement amplitudes
(``|A| / omega^2``, the unit of the response curves).

Numbers for display only: nothing here feeds a table column.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..fit.drum_model import simulate_drum_accel
from ..fit.envelope import FrameEnvelope
from ..model import Machine
from ..model.sensor_response import drum_sample_filter
from ..results.file import FileResult, PassAnalysis, Trace

#: Simulation lead before a sweep (s), from the steady state, as the fit does.
LEAD_S = 1.5
#: Span past the sweep's last frame (s): the low-pass kernel's reach.
TAIL_S = 0.15
#: Frames per sweep drawn (at most): enough for a smooth line.
MAX_FRAMES = 400
#: Frames below this speed are left out, as the fit leaves them out: the drum
#: barely responds there and ``|A| / omega^2`` magnifies the low-pass's tail.
MIN_OMEGA_RAD_S = 40.0
MIN_OMEGA_FRACTION = 0.5  # of omega_n3 at the fitted k1


@dataclass(frozen=True)
class SweepEnvelopes:
    """Measured and simulated order-1 drum envelopes of one sweep.

    Attributes
    ----------
    direction : str
        ``run_up`` or ``run_down``.
    t_s, omega_rad_s : ndarray
        Frame times (s from the log's first sample) and excitation speed (rad/s).
    measured_a1_m : ndarray or None
        Measured drum envelope as displacement (m); None when the raw drum
        samples did not reach the outputs (a long log drawn as an envelope).
    simulated_a1_m : ndarray
        The model's drum envelope at the fitted ``k1``, ``c1`` (m).
    """

    direction: str
    t_s: np.ndarray
    omega_rad_s: np.ndarray
    measured_a1_m: np.ndarray | None
    simulated_a1_m: np.ndarray


def _finite(row: dict, key: str) -> float:
    try:
        v = float(row.get(key))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan
    return v


def _machine(machine: dict[str, object] | None):
    """The :class:`~pipeline.model.Machine` of a file's machine mapping (``FileResult.machine``)."""
    fields = {f.name for f in dataclasses.fields(Machine)}
    m = {k: v for k, v in (machine or {}).items() if k in fields}
    return Machine(**m)


def drum_samples(trace: Trace | None):
    """Raw drum samples (t, values) when the drum's trace (``drum_accel``)
    reached the outputs unreduced; None otherwise."""
    if trace is None or trace.decimation != 1 or trace.t_s.size < 16:
        return None
    return np.asarray(trace.t_s, float), np.asarray(trace.values, float)


def _uniform_grid(t_lo: float, t_hi: float, samples) -> tuple[np.ndarray, np.ndarray | None]:
    """Sample times of the span, and the measured drum values there (or None)."""
    if samples is not None:
        sel = (samples[0] >= t_lo) & (samples[0] < t_hi)
        return samples[0][sel], samples[1][sel]
    return np.arange(t_lo, t_hi, 1e-3), None  # 1 kHz: the rate of most loggers


def _sweep(machine, p: PassAnalysis, curve, samples, k1: float, c1: float,
           tau: float, omega_min: float, scale: float = 1.0) -> SweepEnvelopes | None:
    e = p.excitation
    t_lo = max(float(curve.t_s[0]) - LEAD_S, float(e.t_s[0]), p.window.t_start_s)
    t_hi = min(float(curve.t_s[-1]) + TAIL_S, float(e.t_s[-1]))
    t, values = _uniform_grid(t_lo, t_hi, samples)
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


def sweep_envelopes(fr: FileResult, p: PassAnalysis) -> tuple[SweepEnvelopes, ...]:
    """The fit's comparison for one pass of ``fr``, sweep by sweep
    (:func:`pass_sweeps` with the file's machine and drum trace)."""
    return pass_sweeps(p, fr.machine, drum_samples(fr.trace("drum_accel")))


def pass_sweeps(p: PassAnalysis, machine: dict[str, object] | None,
                samples) -> tuple[SweepEnvelopes, ...]:
    """The fit's comparison for one pass, sweep by sweep; empty when the pass has no
    reported ``k1`` (nothing was fitted, or the fit's number is not the pass's)
    or no excitation.

    ``machine`` is the file's machine mapping (``FileResult.machine``);
    ``samples`` the raw drum samples (:func:`drum_samples`) or None.
    Never raises: a display aid is not worth a report.
    """
    row = p.result.row
    k1, c1 = _finite(row, "k1_n_per_m"), _finite(row, "c1_ns_per_m")
    if not (math.isfinite(k1) and k1 > 0) or p.excitation is None or not p.curves:
        return ()
    if not math.isfinite(c1) or c1 < 0:
        return ()
    tau = _finite(row, "lag_correction_s")
    tau = tau if math.isfinite(tau) else 0.0
    # the fit's amplitude scale (drum gain, m0r against the machine file)
    scale = _finite(row, "drum_scale")
    scale = scale if math.isfinite(scale) and scale > 0 else 1.0
    try:
        model = _machine(machine)
        wn3 = _finite(row, "omega_n3_rad_s")
        omega_min = max(MIN_OMEGA_RAD_S, MIN_OMEGA_FRACTION * wn3 if math.isfinite(wn3) else 0.0)
        out = [_sweep(model, p, c, samples, k1, c1, tau, omega_min, scale)
               for c in p.curves if c.t_s.size > 8]
    except Exception:  # noqa: BLE001 - the figure falls back to the measured curves
        return ()
    return tuple(s for s in out if s is not None)

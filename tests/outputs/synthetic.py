"""A small analyzed log built by hand from the exact linear model (no pipeline stages).

The drum force of a run-up, steady part and run-down drives
:func:`pipeline.model.linear_response`; the stage results (excitation, order
amplitudes, chassis motion, response curves, fitted curve) are the model's own
steady-state values, so the outputs can be checked against known numbers.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import scipy.signal

from pipeline.fit.sweep_envelopes import compared_envelopes
from pipeline.model import Machine, linear_response, modal_state_space, natural_modes
from pipeline.model.response import steady_response
from pipeline.outputs.viewer_data import channel_trace, speed_trace
from pipeline.recording import Channel, PassWindow, SpeedSeries
from pipeline.results.diagnostic import Diagnostic
from pipeline.results.file import FileResult, PassAnalysis
from pipeline.results.fit import CONTRACT_COLUMNS, FittedCurve, PassResult
from pipeline.results.spectral import Indicators, ResponseCurve, Spectrogram
from pipeline.results.tracking import ORDERS, ChassisMotion, Excitation, OrderAmplitudes

RATE_HZ = 500.0
K1 = 2.0e7
C1 = 3.0e4
FRAME_HZ = 20.0


def machine() -> Machine:
    return dataclasses.replace(Machine.paper(), c2_ns_per_m=2e4, c3_ns_per_m=2e4)


def omega_profile(t: np.ndarray, t0: float, omega_max: float = 180.0) -> np.ndarray:
    """Run-up over 4 s, steady 4 s, run-down 4 s, from ``t0``; 0 outside."""
    u = t - t0
    return np.where(u < 0, 0.0, np.where(u < 4, omega_max * u / 4, np.where(
        u < 8, omega_max, np.where(u < 12, omega_max * (12 - u) / 4, 0.0))))


def simulate(n_passes: int = 2):
    """Sample times, omega, theta and the exact time response of the log."""
    m = machine()
    t_end = 1.0 + 14.0 * n_passes
    t = np.arange(int(t_end * RATE_HZ)) / RATE_HZ
    starts = [1.0 + 14.0 * j for j in range(n_passes)]
    omega = sum(omega_profile(t, s) for s in starts)
    theta = np.cumsum(omega) / RATE_HZ
    domega = np.gradient(omega, 1 / RATE_HZ)
    force = m.m0r_kgm * (omega**2 * np.sin(theta) - domega * np.cos(theta))
    resp = linear_response(modal_state_space(m, K1, C1), force, 1 / RATE_HZ)
    return t, omega, theta, resp, starts, t_end


def build(source: str = "synthetic.mcap", n_passes: int = 2, fail_pass: int | None = None
          ) -> FileResult:
    """An analyzed two-pass log; ``fail_pass`` marks one pass not identifiable (no k1)."""
    m = machine()
    t, omega, theta, resp, starts, t_end = simulate(n_passes)
    names = ("drum_accel", "frame_front_accel", "frame_rear_accel")
    channels = {n: Channel(n, 0.0, RATE_HZ, resp.point_accel_mps2[:, j].astype(np.float32),
                           np.zeros(t.size, np.uint8)) for j, n in enumerate(names)}
    t_speed = np.arange(0, t_end, 0.05)
    speed = SpeedSeries(t_speed, np.interp(t_speed, t, omega) * 60 / (2 * np.pi))
    wn = natural_modes(m, K1).omega_n_rad_s
    passes = []
    for j, s in enumerate(starts):
        win = PassWindow(j + 1, s, s + 12.0, (s, s + 4), (s + 4, s + 8), (s + 8, s + 12))
        tf = np.arange(s, s + 12.0, 1 / FRAME_HZ)
        wf = np.interp(tf, t, omega)
        ex = Excitation(tf, wf, np.full(tf.size, 0.5), np.gradient(wf, tf),
                        np.interp(tf, t, theta), wf > 5.0, 0.03, 0.002)
        sr = steady_response(m, K1, np.maximum(wf, 1e-3), C1)
        acc = -(np.maximum(wf, 1e-3) ** 2)
        orders = np.zeros((tf.size, len(ORDERS)), complex)
        orders[:, ORDERS.index(1.0)] = sr.x1_m * acc
        oa = OrderAmplitudes(tf, ORDERS, orders, orders * 0.1, orders * 0.1,
                             np.ones(tf.size, bool), 2.0)
        ch = ChassisMotion(tf, sr.x1_m, sr.x_m, sr.phi_rad)
        up = tf < s + 4
        down = tf >= s + 8
        curves = tuple(ResponseCurve(d, tf[k], wf[k], np.full(k.sum(), 0.5), np.abs(sr.x1_m[k]),
                                     np.abs(sr.x_m[k]), np.abs(sr.phi_rad[k]))
                       for d, k in (("run_up", up), ("run_down", down)))
        ind = Indicators(tf, np.zeros(tf.size), np.zeros(tf.size), np.zeros(tf.size),
                         np.zeros(tf.size, bool), 0.0, 0.0, 0.0, 0.0, None)
        grid = np.linspace(5, 200, 200)
        fsr = steady_response(m, K1, grid, C1)
        fitted = FittedCurve(grid, np.abs(fsr.x1_m), np.abs(fsr.x_m), np.abs(fsr.phi_rad))
        ok = fail_pass != j + 1
        k1 = K1 * (1 + 0.05 * j) if ok else np.nan
        row: dict[str, object] = {c: np.nan for c in CONTRACT_COLUMNS}
        row.update(source=source, **{"pass": j + 1}, t_start_s=win.t_start_s,
                   t_end_s=win.t_end_s, status="ok" if ok else "not_identifiable",
                   k1_n_per_m=k1, k1_low_n_per_m=k1 * 0.9, k1_high_n_per_m=k1 * 1.1,
                   c1_ns_per_m=C1 if ok else np.nan,
                   omega_n1_rad_s=wn[0] if ok else np.nan, omega_n2_rad_s=wn[1] if ok else np.nan,
                   omega_n3_rad_s=wn[2] if ok else np.nan, omega_op_rad_s=180.0,
                   message="" if ok else "sweep too fast", cmv_steady=0.0,
                   advice="keep compacting" if ok else "")
        pr = PassResult(source, j + 1, str(row["status"]), str(row["message"]), row,
                        fitted if ok else None, () if ok else (f"{source}: pass {j + 1}: no k1",))
        passes.append(PassAnalysis(win, pr, None, ex, oa, ch, curves, (), ind))
    # the fit's sweep envelopes, as the chain's envelopes stage gives each pass
    rec = SimpleNamespace(machine=m, channels=channels)
    passes = [dataclasses.replace(pa, sweeps=compared_envelopes(rec, pa.window, pa.excitation,
                                                                pa.curves, pa.result))
              for pa in passes]
    f, ts, sxx = scipy.signal.spectrogram(channels["drum_accel"].values, RATE_HZ, nperseg=256)
    spec = Spectrogram("drum_accel", ts, f, (10 * np.log10(sxx.T + 1e-12)).astype(np.float32))
    traces = tuple(channel_trace(c) for c in channels.values()) + (speed_trace(speed),)
    said = (Diagnostic("drum_accel: 3 samples clipped", source, "drum_accel", t_start_s=2.0),)
    said += tuple(Diagnostic(w, source, pass_no=p.window.index, t_start_s=p.window.t_start_s)
                  for p in passes for w in p.result.warnings)
    return FileResult(
        source=source, path=f"logs/{source}", sha256="ab" * 32, status="read", format="mcap",
        duration_s=t_end, machine=dataclasses.asdict(m), machine_source="test",
        pickup_lag_s=0.03, pickup_lag_std_s=0.002, passes=tuple(passes), diagnostics=said, traces=traces,
        spectrograms=(spec,), processing=("read", "tracked"))


def compared(fr: FileResult, p: PassAnalysis):
    """The fit's sweep envelopes of pass ``p`` of a synthetic file result at the
    parameters of its row (:func:`pipeline.fit.compared_envelopes`), from the
    file's raw drum trace."""
    tr = fr.trace("drum_accel")
    valid = np.isfinite(tr.values)
    drum = Channel("drum_accel", float(tr.t_s[0]), RATE_HZ,
                   np.where(valid, tr.values, 0.0).astype(np.float32),
                   np.where(valid, 0, 1).astype(np.uint8))
    rec = SimpleNamespace(machine=machine(), channels={"drum_accel": drum})
    return compared_envelopes(rec, p.window, p.excitation, p.curves, p.result)

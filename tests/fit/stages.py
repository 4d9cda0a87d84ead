"""Stage results of a simulated pass, built in the tests from the truth (the
fit's inputs without the tracking and spectral stages)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pipeline.recording import Channel, PassWindow, Recording
from pipeline.results.spectral import Indicators, ResponseCurve
from pipeline.results.tracking import ChassisMotion
from pipeline.tracking import chassis_motion, order_amplitudes

from .simpass import SimPass

CHANNELS = ("drum_accel", "frame_front_accel", "frame_rear_accel")


def recording(sp: SimPass, source: str = "sim.mcap", nan_span_s=None) -> Recording:
    chans = {}
    for j, name in enumerate(CHANNELS):
        v = sp.accel_mps2[:, j].astype(float).copy()
        flags = np.zeros(v.size, np.uint8)
        if nan_span_s is not None and name == "drum_accel":
            sel = (sp.t_s >= nan_span_s[0]) & (sp.t_s < nan_span_s[1])
            v[sel], flags[sel] = np.nan, 1
        chans[name] = Channel(name, float(sp.t_s[0]), sp.rate_hz, v, flags)
    return Recording(source, source, "0" * 64, "mcap", 1_780_300_800_000_000_000, sp.machine,
                     "test", chans, None)


def window(sp: SimPass, **kw) -> PassWindow:
    args = dict(index=1, t_start_s=float(sp.t_s[0]), t_end_s=float(sp.t_s[-1]),
                run_up=sp.run_up, steady=sp.steady, run_down=sp.run_down)
    args.update(kw)
    return PassWindow(**args)


def quality(bad: bool = False, reason: str = ""):
    # the fields of PassQuality the fit reads: every frame sensor usable, no clipping
    return SimpleNamespace(bad_data=bad, reason=reason, reduced=False, drum_only=False,
                           notes=(), warnings=())


def chassis(sp: SimPass, excitation, rec: Recording, win: PassWindow) -> ChassisMotion:
    """Order-1 displacement amplitudes by the tracking stage's order tracker."""
    orders = order_amplitudes(rec, win, excitation)
    return chassis_motion(orders, excitation, sp.machine)


def curves(sp: SimPass, ch: ChassisMotion, excitation) -> list[ResponseCurve]:
    out = []
    for name, (t0, t1) in (("run_up", sp.run_up), ("run_down", sp.run_down)):
        sel = (ch.t_s >= t0) & (ch.t_s < t1)
        w = excitation.omega_at(ch.t_s[sel])
        out.append(ResponseCurve(name, ch.t_s[sel], w, np.full(w.size, 0.1),
                                 np.abs(ch.x1_m[sel]), np.abs(ch.x_m[sel]),
                                 np.abs(ch.phi_rad[sel])))
    return out


def indicators(sp: SimPass, liftoff_from_s: float | None = None) -> Indicators:
    t = np.arange(sp.t_s[0], sp.t_s[-1], 0.1)
    lo = np.zeros(t.size, bool) if liftoff_from_s is None else t >= liftoff_from_s
    z = np.zeros(t.size)
    first = None if liftoff_from_s is None else float(t[lo][0])
    return Indicators(t, z + 3.0, z, z, lo, 3.0, 0.0, 0.0, float(lo.mean()), first)


def stage_results(sp: SimPass, excitation=None, **kw):
    ex = excitation or sp.excitation_true()
    rec = recording(sp, nan_span_s=kw.pop("nan_span_s", None))
    win = window(sp, **kw.pop("window", {}))
    ch = chassis(sp, ex, rec, win)
    return dict(recording=rec, window=win, quality=quality(),
                excitation=ex, orders=None, chassis=ch,
                indicators=indicators(sp, kw.pop("liftoff_from_s", None)),
                curves=curves(sp, ch, ex))

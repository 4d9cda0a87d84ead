"""Robustness of the whole chain to logs that are legal under the data contract
but unlike the project's sample logs.

Each case varies one factor from a nominal pass (paper machine with light
mount damping, k1 = 2e7 N/m, zeta 0.15, 264 rad/s, 2 s idle, 3 s run-up, 6 s
steady, 3 s run-down, 1 kHz accelerometers, 50 Hz pickup 30 ms late), is
written as an MCAP log and analyzed by :func:`pipeline.chain.analyze_file`,
the reader included. A case is acceptable when its pass is ``ok`` with
``|k1 error| < 1 %`` and an interval covering the true ``k1``, or when it is
not ``ok`` (where an honest answer may be: no speed pickup, clipping), carries
no ``k1`` with a tight interval that misses the truth, and says why in its
message. Lift-off cases (unilateral soil) must come out ``loss_of_contact``.
At 200 Hz the orders above Nyquist must be NaN in the order tracks.

``pytest -s`` prints the table (case, status, k1 error, covered, message).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest

from pipeline.chain import analyze_file, single_threaded_blas
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine, omega_n3
from pipeline.recording import FLAG_NAN, Recording
from pipeline.simulate.profiles import PassSpec
from pipeline.simulate.run import simulate_run
from pipeline.simulate.samples import heavy_roller, paper_damped
from pipeline.simulate.sensors import SensorSpec

K1 = 2.0e7
ZETA = 0.15
OMEGA_OP_RAD_S = 264.0
#: Largest |k1 error| of an ``ok`` pass (fraction).
MAX_OK_ERR = 0.01
#: An interval narrower than this (relative full width) counts as tight.
TIGHT_WIDTH = 0.10


@dataclass(frozen=True)
class Case:
    """One factor varied from the nominal pass."""

    name: str
    k1_n_per_m: float = K1
    zeta: float = ZETA
    omega_op_rad_s: float = OMEGA_OP_RAD_S
    run_up_s: float = 3.0
    run_down_s: float = 3.0
    machine: Callable[[], Machine] = paper_damped
    sensors: dict = field(default_factory=dict)
    write: dict = field(default_factory=dict)
    edit: Callable[[Recording, dict], Recording] | None = None
    # statuses other than "ok" that are an honest answer for this case
    may_fail: bool = False
    seed: int = 7
    contact: str = "bilateral"
    # the one status that is right (lift-off), when not "ok"
    expect: str | None = None


def _no_speed(rec: Recording, truth: dict) -> Recording:
    return dataclasses.replace(rec, speed=None)


def _no_rear(rec: Recording, truth: dict) -> Recording:
    ch = dict(rec.channels)
    del ch["frame_rear_accel"]
    return dataclasses.replace(rec, channels=ch, sensors={k: v for k, v in rec.sensors.items()
                                                          if k in ch})


def _scattered_nan(rec: Recording, truth: dict) -> Recording:
    rng = np.random.default_rng(99)
    ch = dict(rec.channels)
    for name, c in rec.channels.items():
        v, f = c.values.copy(), c.flags.copy()
        hit = rng.random(v.size) < 0.02
        v[hit] = np.nan
        f[hit] |= FLAG_NAN
        ch[name] = dataclasses.replace(c, values=v, flags=f)
    return dataclasses.replace(rec, channels=ch)


def _frames_at_half_rate(rec: Recording, truth: dict) -> Recording:
    ch = dict(rec.channels)
    for name in ("frame_front_accel", "frame_rear_accel"):
        c = ch[name]
        ch[name] = dataclasses.replace(c, rate_hz=c.rate_hz / 2, values=c.values[::2].copy(),
                                       flags=c.flags[::2].copy())
    return dataclasses.replace(rec, channels=ch)


def _channels_offset(rec: Recording, truth: dict) -> Recording:
    """Each channel starts at its own time: the frames 37 and 81 samples late."""
    ch = dict(rec.channels)
    for name, k in (("frame_front_accel", 37), ("frame_rear_accel", 81)):
        c = ch[name]
        ch[name] = dataclasses.replace(c, t0_s=c.t0_s + k / c.rate_hz, values=c.values[k:].copy(),
                                       flags=c.flags[k:].copy())
    return dataclasses.replace(rec, channels=ch)


def _run_up_mid(case: Case) -> float:
    return 2.0 + 0.5 * case.run_up_s


def _peak_accel(case: Case) -> float:
    """Largest drum acceleration of the steady response up to omega_op (m/s^2)."""
    from pipeline.model import steady_response
    from pipeline.simulate.profiles import soil_damping_ns_per_m

    m = case.machine()
    c1 = soil_damping_ns_per_m(case.k1_n_per_m, case.zeta, m.m1_kg)
    w = np.linspace(20.0, case.omega_op_rad_s, 2000)
    return float(np.max(w**2 * np.abs(steady_response(m, case.k1_n_per_m, w, c1).x1_m)))


NOMINAL = Case("nominal")
CLIP_PEAK = Case("clip reference", zeta=0.08, omega_op_rad_s=1.6 * 102.5, may_fail=True)


def _cases() -> list[Case]:
    k9 = 9.0e7
    heavy = heavy_roller()
    clip = 0.9 * _peak_accel(NOMINAL)
    return [
        NOMINAL,
        Case("accel 200 Hz", sensors={"accel_rate_hz": 200.0}),
        Case("accel 200 Hz, k1 9e7", k1_n_per_m=k9, sensors={"accel_rate_hz": 200.0},
             omega_op_rad_s=1.8 * omega_n3(paper_damped(), k9)),
        Case("accel 500 Hz", sensors={"accel_rate_hz": 500.0}),
        Case("accel 1024 Hz", sensors={"accel_rate_hz": 1024.0}),
        Case("frames at half the drum rate", edit=_frames_at_half_rate),
        Case("channels offset in time", edit=_channels_offset),
        Case("accel 4000 Hz", sensors={"accel_rate_hz": 4000.0}),
        Case("pickup 10 Hz", sensors={"speed_rate_hz": 10.0}),
        Case("pickup 100 Hz", sensors={"speed_rate_hz": 100.0}),
        Case("pickup lag 5 ms", sensors={"speed_lag_s": 0.005}),
        Case("pickup lag 60 ms", sensors={"speed_lag_s": 0.060}),
        Case("pickup lag 100 ms", sensors={"speed_lag_s": 0.100}),
        Case("pickup noise 3 rpm", sensors={"speed_noise_rpm": 3.0}),
        Case("pickup 10 Hz, lag 100 ms", sensors={"speed_rate_hz": 10.0, "speed_lag_s": 0.1}),
        Case("drum noise 2 m/s^2", sensors={"accel_noise_mps2": (2.0, 0.02, 0.02)}),
        Case("ramps 1 s", run_up_s=1.0, run_down_s=1.0, may_fail=True),
        Case("ramps 8 s", run_up_s=8.0, run_down_s=8.0),
        # a soft soil and a low operating ratio: too little sweep above resonance
        # for the tracker to measure the pickup lag
        Case("lag unmeasurable, 50 ms", k1_n_per_m=1.32e7, zeta=0.11,
             omega_op_rad_s=1.53 * omega_n3(paper_damped(), 1.32e7),
             sensors={"speed_lag_s": 0.05}),
        Case("lag unmeasurable, 100 ms", k1_n_per_m=1.32e7, zeta=0.11,
             omega_op_rad_s=1.53 * omega_n3(paper_damped(), 1.32e7),
             sensors={"speed_lag_s": 0.10}),
        Case("zeta 0.05", zeta=0.05),
        Case("zeta 0.3", zeta=0.3),
        Case("k1 9e7", k1_n_per_m=k9,
             omega_op_rad_s=1.8 * omega_n3(paper_damped(), k9)),
        Case("heavy roller", k1_n_per_m=4e7, machine=heavy_roller,
             omega_op_rad_s=1.9 * omega_n3(heavy, 4e7)),
        Case("no pass markers", write={"pass_markers": False}),
        Case("blocks of 50", sensors={"block_samples": 50}, write={"block_samples": 50}),
        Case("blocks of 1000", sensors={"block_samples": 1000}, write={"block_samples": 1000}),
        Case("no speed channel", edit=_no_speed, may_fail=True),
        Case("no speed, no markers", edit=_no_speed, write={"pass_markers": False},
             may_fail=True),
        Case("no speed, zeta 0.05", zeta=0.05, edit=_no_speed, may_fail=True),
        Case("no speed, ramps 1.5 s", run_up_s=1.5, run_down_s=1.5, edit=_no_speed,
             may_fail=True),
        Case("no speed, k1 1e7", k1_n_per_m=1e7, edit=_no_speed, may_fail=True),
        Case("no speed, heavy roller", k1_n_per_m=4e7, machine=heavy_roller,
             omega_op_rad_s=1.9 * omega_n3(heavy, 4e7), edit=_no_speed, may_fail=True),
        Case("no speed, k1 6e7 zeta 0.1", k1_n_per_m=6e7, zeta=0.1, edit=_no_speed,
             may_fail=True),
        Case("no speed, accel 200 Hz", sensors={"accel_rate_hz": 200.0}, edit=_no_speed,
             may_fail=True),
        Case("no speed, ratio 1.4", omega_op_rad_s=1.4 * omega_n3(paper_damped(), K1),
             edit=_no_speed, may_fail=True),
        Case("rear frame missing", edit=_no_rear),
        Case("2 % NaN scattered", edit=_scattered_nan),
        Case("dropped block in run-up",
             sensors={"dropped_blocks": (("drum_accel", _run_up_mid(NOMINAL)),)}),
        Case("drum bias 2 m/s^2", sensors={"accel_bias_mps2": (2.0, -0.02, 0.015)}),
        Case("drum clipped in steady", sensors={"accel_range_mps2": clip}, may_fail=True),
        # a light soil and a low operating speed: the resonance peak stands above
        # steady operation, and a range just below it clips the sweeps only
        # unilateral soil: a stiff soil under the paper's machine throws the drum
        Case("lift-off", k1_n_per_m=6e7, contact="unilateral", expect="loss_of_contact"),
        Case("lift-off, accel 200 Hz", k1_n_per_m=6e7, contact="unilateral",
             expect="loss_of_contact", sensors={"accel_rate_hz": 200.0}),
        dataclasses.replace(CLIP_PEAK, name="clipped 5 % below peak",
                            sensors={"accel_range_mps2": 0.95 * _peak_accel(CLIP_PEAK)}),
        dataclasses.replace(CLIP_PEAK, name="clipped 12 % below peak",
                            sensors={"accel_range_mps2": 0.88 * _peak_accel(CLIP_PEAK)}),
    ]


@dataclass(frozen=True)
class Outcome:
    case: str
    status: str
    err: float  # k1 / truth - 1, NaN without k1
    covered: bool | None
    width: float  # relative full width of the interval, NaN without one
    message: str
    passes: int

    def acceptable(self, may_fail: bool, expect: str | None = None) -> tuple[bool, str]:
        if self.passes != 1:
            return False, f"{self.passes} passes found, expected 1"
        if expect is not None:
            ok = self.status == expect and bool(self.message)
            return ok, "" if ok else f"status {self.status}, expected {expect}"
        if self.status == "ok":
            if not abs(self.err) < MAX_OK_ERR:
                return False, f"ok with k1 error {100 * self.err:+.2f} %"
            if not self.covered:
                return False, "ok but the interval misses the true k1"
            return True, ""
        if not may_fail:
            return False, f"status {self.status} on a pass that should fit"
        if not self.message:
            return False, f"status {self.status} without a message"
        if np.isfinite(self.err) and self.width < TIGHT_WIDTH and not self.covered:
            return False, "a tight interval that misses the truth"
        return True, ""


def run_case(case: Case, folder) -> tuple[Outcome, object]:
    spec = PassSpec(case.k1_n_per_m, case.zeta, case.omega_op_rad_s, idle_before_s=2.0,
                    run_up_s=case.run_up_s, steady_s=6.0, run_down_s=case.run_down_s)
    sensors = SensorSpec(**case.sensors)
    rec, truth = simulate_run(case.machine(), [spec], sensors, seed=case.seed,
                              t0_ns=1_780_300_800_000_000_000, source="case.mcap",
                              contact=case.contact)
    if case.edit is not None:
        rec = case.edit(rec, truth)
    path = folder / (case.name.replace(" ", "_").replace("/", "").replace("%", "pct")
                     .replace("^", "") + ".mcap")
    write_mcap(path, rec, **case.write)
    fr = analyze_file(str(path), keep_orders=True)
    assert fr.status == "read", fr.reason
    if not fr.passes:
        return Outcome(case.name, "none", math.nan, None, math.nan, "no pass found", 0), fr
    row = fr.passes[0].result.row
    k1 = float(row["k1_n_per_m"])
    lo, hi = float(row["k1_low_n_per_m"]), float(row["k1_high_n_per_m"])
    err = k1 / case.k1_n_per_m - 1.0 if np.isfinite(k1) else math.nan
    covered = bool(lo <= case.k1_n_per_m <= hi) if np.isfinite(lo) else None
    width = (hi - lo) / case.k1_n_per_m if np.isfinite(lo) else math.nan
    return Outcome(case.name, str(row["status"]), err, covered, width,
                   str(row["message"]), len(fr.passes)), fr


def _table(rows: list[tuple[Outcome, bool, str]]) -> str:
    lines = [f"{'case':26s} {'status':17s} {'k1 err %':>9s} {'width %':>8s} {'covered':>8s}"
             f"  verdict / message"]
    for o, ok, why in rows:
        err = f"{100 * o.err:+.3f}" if np.isfinite(o.err) else "-"
        width = f"{100 * o.width:.2f}" if np.isfinite(o.width) else "-"
        cov = "-" if o.covered is None else ("yes" if o.covered else "NO")
        verdict = "ok" if ok else f"FAIL: {why}"
        msg = f" | {o.message[:90]}" if o.message else ""
        lines.append(f"{o.case:26s} {o.status:17s} {err:>9s} {width:>8s} {cov:>8s}  "
                     f"{verdict}{msg}")
    return "\n".join(lines)


@pytest.fixture(scope="module")
def matrix(tmp_path_factory):
    single_threaded_blas()
    folder = tmp_path_factory.mktemp("robust")
    rows, results = [], {}
    for case in _cases():
        o, fr = run_case(case, folder)
        ok, why = o.acceptable(case.may_fail, case.expect)
        rows.append((o, ok, why))
        results[case.name] = fr
    print("\nrobustness matrix (one factor varied from the nominal pass)\n" + _table(rows))
    return rows, results


@pytest.mark.slow
def test_every_case_is_acceptable(matrix):
    rows, _ = matrix
    bad = [(o.case, why) for o, ok, why in rows if not ok]
    assert not bad, bad


@pytest.mark.slow
def test_orders_above_nyquist_are_invalid_not_aliased(matrix):
    _, results = matrix
    pa = results["accel 200 Hz"].passes[0]
    orders, exc = pa.orders, pa.excitation
    nyq = np.pi * 200.0
    w = np.interp(orders.t_s, exc.t_s, exc.omega_rad_s)
    for j, k in enumerate(orders.orders):
        above = exc.vibrating & (k * w >= nyq)
        below = orders.valid & (k * w < 0.9 * nyq) & (w > 60.0)
        if above.any():
            assert np.all(np.isnan(orders.drum_mps2[above, j])), k
        # where the order lies well below Nyquist it is still measured
        if below.any():
            assert np.isfinite(orders.drum_mps2[below, j]).mean() > 0.95, k

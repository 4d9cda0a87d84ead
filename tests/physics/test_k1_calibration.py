"""Accuracy and interval calibration of the k1 fit over a batch of simulated
passes, beside the plain quasi-static fit it must beat.

Each pass draws k1 in 1e7-9e7 N/m (log-uniform), the soil damping ratio in
0.05-0.3, run-up and run-down of 1.5-5 s, the operating speed at 1.4-2.2
omega_n3, white noise of 0.2-2 m/s^2 on the drum and a pickup lag of 20-60 ms.
The fit sees the excitation either exactly (``true``) or as a pickup-like
tracker output (``degraded``: lagged, noisy, 1-rpm quantized, smoothed, shifted
back by a lag estimate with 3 ms error); the baseline sees the raw pickup speed.

A second batch runs end to end (``tracker``): the project's simulator writes
runs of five passes (drum noise 0.05-1 m/s^2 per run, pickup lag 20-60 ms,
1-rpm pickup at 50 Hz, sensor bias, engine tone), and the pass splitter, the
excitation tracker, the order tracker and the spectral stage feed ``fit_pass``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pytest

from pipeline import fit, segment, spectral, tracking
from pipeline.chain import single_threaded_blas
from pipeline.fit.baseline import fit_k1_quasi_static
from pipeline.fit.timefit import fit_k1
from pipeline.model import omega_n3
from pipeline.model.tolerances import calibrated
from pipeline.simulate.profiles import PassSpec
from pipeline.simulate.run import simulate_run
from pipeline.simulate.samples import paper_damped
from pipeline.simulate.sensors import SensorSpec
from tests.fit.simpass import simulate_pass

N_PASSES = 50
N_RUNS, PASSES_PER_RUN = 12, 5


@dataclass(frozen=True)
class Draw:
    k1: float
    zeta: float
    t_up: float
    t_down: float
    noise: float
    op_ratio: float
    lag_s: float
    init_factor: float
    seed: int


def _draws(n: int, seed: int) -> list[Draw]:
    rng = np.random.default_rng(seed)
    return [Draw(float(np.exp(rng.uniform(np.log(1e7), np.log(9e7)))), rng.uniform(0.05, 0.3),
                 rng.uniform(1.5, 5.0), rng.uniform(1.5, 5.0), rng.uniform(0.2, 2.0),
                 rng.uniform(1.4, 2.2), rng.uniform(0.02, 0.06), rng.uniform(0.85, 1.15),
                 1000 + i) for i in range(n)]


@dataclass
class Tally:
    err: list
    covered: list
    width: list
    z: list
    cpu_s: list

    @classmethod
    def new(cls):
        return cls([], [], [], [], [])

    def add(self, f, k1, cpu_s=0.0):
        self.add_values(f.k1_n_per_m, f.k1_low_n_per_m, f.k1_high_n_per_m, f.k1_rel_std, k1,
                        cpu_s)

    def add_values(self, k1_fit, low, high, rel_std, k1, cpu_s=0.0):
        e = k1_fit / k1 - 1.0
        self.err.append(abs(e))
        self.covered.append(low <= k1 <= high)
        self.width.append((high - low) / k1)
        self.z.append(e / rel_std)
        self.cpu_s.append(cpu_s)

    def line(self, name: str) -> str:
        return (f"{name:34s} median |err| {100 * np.median(self.err):6.3f} %  worst "
                f"{100 * np.max(self.err):6.3f} %  coverage {100 * np.mean(self.covered):5.1f} %"
                f"  median width {100 * np.median(self.width):6.3f} %  rms z "
                f"{np.sqrt(np.mean(np.square(self.z))):5.2f}  cpu/pass "
                f"{np.median(self.cpu_s):.2f} s")


@pytest.fixture(scope="module", autouse=True)
def _one_blas_thread():
    # the batch's workers fit on one BLAS thread; a threaded BLAS spends more
    # time spinning than computing on these small matrices
    single_threaded_blas()


@pytest.fixture(scope="module")
def batch():
    fits = {"true": Tally.new(), "degraded": Tally.new(), "baseline": Tally.new()}
    for d in _draws(N_PASSES, seed=20261214):
        sp = simulate_pass(d.k1, d.zeta, op_ratio=d.op_ratio, t_up_s=d.t_up, t_down_s=d.t_down,
                           noise_mps2=d.noise, seed=d.seed)
        rng = np.random.default_rng(d.seed + 7)
        valid = np.ones(sp.t_s.size, bool)
        init = d.k1 * d.init_factor
        # an exact machine file declared so: the intervals are the data's own
        exact = calibrated(sp.machine, drum_gain=0.02)
        c0 = time.process_time()
        f = fit_k1(exact, sp.t_s, sp.drum, valid, sp.theta_rad, sp.omega_rad_s,
                   sp.domega_rad_s2, sp.segments, init)
        fits["true"].add(f, d.k1, time.process_time() - c0)
        ex = sp.excitation_degraded(rng, lag_s=d.lag_s)
        th, w = ex.theta_at(sp.t_s), ex.omega_at(sp.t_s)
        dw = np.interp(sp.t_s, ex.t_s, ex.domega_rad_s2)
        c0 = time.process_time()
        f = fit_k1(exact, sp.t_s, sp.drum, valid, th, w, dw, sp.segments, init,
                   lag_std_s=ex.pickup_lag_std_s)
        fits["degraded"].add(f, d.k1, time.process_time() - c0)
        q = fit_k1_quasi_static(sp.machine, sp.t_s, sp.drum, th, sp.pickup_omega(d.lag_s, rng=rng),
                                sp.segments, init)
        fits["baseline"].add(q, d.k1)
    print(f"\nk1 calibration over {N_PASSES} simulated passes")
    print(fits["true"].line("time-domain fit, true excitation"))
    print(fits["degraded"].line("time-domain fit, degraded pickup"))
    print(fits["baseline"].line("quasi-static baseline, raw pickup"))
    return fits


@pytest.fixture(scope="module")
def tracker_batch():
    # the machine file exact and declared so (the sensor's gain free under its
    # prior): the intervals are then the data's own, which this batch calibrates
    machine = calibrated(paper_damped(), drum_gain=0.02)
    rng = np.random.default_rng(4242)
    fits = {"tracker": Tally.new(), "baseline": Tally.new()}
    statuses = []
    for r in range(N_RUNS):
        passes = []
        for _ in range(PASSES_PER_RUN):
            k1 = float(np.exp(rng.uniform(np.log(1e7), np.log(9e7))))
            passes.append(PassSpec(k1, rng.uniform(0.05, 0.3),
                                   rng.uniform(1.4, 2.2) * omega_n3(machine, k1),
                                   idle_before_s=1.5, run_up_s=rng.uniform(1.5, 5.0),
                                   steady_s=3.0, run_down_s=rng.uniform(1.5, 5.0)))
        sensors = SensorSpec(accel_noise_mps2=(rng.uniform(0.05, 1.0), 0.02, 0.02),
                             speed_lag_s=rng.uniform(0.02, 0.06))
        rec, truth = simulate_run(machine, passes, sensors, seed=500 + r, t0_ns=0,
                                  source=f"run{r}.mcap")
        windows = segment.split_passes(rec)
        for w, ex in zip(windows, tracking.track_excitation(rec, windows), strict=True):
            k1 = min(truth["passes"], key=lambda p: abs(p["t_start_s"] - w.t_start_s))[
                "k1_n_per_m"]
            orders = tracking.order_amplitudes(rec, w, ex)
            chassis = tracking.chassis_motion(orders, ex, machine)
            curves = list(spectral.response_curves(w, ex, chassis))
            ind = spectral.indicators(orders, ex, w, machine)
            c0 = time.process_time()
            res = fit.fit_pass(rec, w, segment.pass_quality(rec, w), ex, orders, chassis, ind,
                               curves)
            cpu = time.process_time() - c0
            statuses.append(res.status)
            if res.status != "ok":
                print(f"  not ok: k1 {k1:.3g}: {res.status}: {res.message}")
                continue
            row = res.row
            fits["tracker"].add_values(row["k1_n_per_m"], row["k1_low_n_per_m"],
                                       row["k1_high_n_per_m"], row["k1_rel_std"], k1, cpu)
            drum = rec.channels["drum_accel"].window(w.t_start_s, w.t_end_s)
            t = drum.times_s()
            pickup = np.interp(t, rec.speed.t_s, rec.speed.omega_rad_s)
            q = fit_k1_quasi_static(machine, t, np.nan_to_num(drum.values.astype(float)),
                                    ex.theta_at(t), pickup, [w.run_up, w.run_down],
                                    row["k1_n_per_m"])
            fits["baseline"].add(q, k1)
    print(f"\nk1 calibration end to end over {len(statuses)} simulated passes "
          f"({statuses.count('ok')} ok)")
    print(fits["tracker"].line("time-domain fit, project tracker"))
    print(fits["baseline"].line("quasi-static baseline, raw pickup"))
    return fits, statuses


@pytest.mark.slow
def test_end_to_end_batch_meets_the_bars(tracker_batch):
    fits, statuses = tracker_batch
    # every pass sweeps to at least 1.4 omega_n3 in contact: all must be ok
    assert len(statuses) == N_RUNS * PASSES_PER_RUN
    assert statuses.count("ok") == len(statuses)
    t, base = fits["tracker"], fits["baseline"]
    assert np.median(t.err) <= 0.003
    assert np.max(t.err) <= 0.015
    assert np.mean(t.covered) >= 0.90
    assert 0.6 <= float(np.sqrt(np.mean(np.square(t.z)))) <= 1.3
    assert np.median(t.err) < 0.5 * np.median(base.err)
    assert np.max(t.err) < np.max(base.err)
    assert np.median(t.width) < np.median(base.width)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["true", "degraded"])
def test_accuracy_bar(batch, which):
    t = batch[which]
    assert np.median(t.err) <= 0.003
    assert np.max(t.err) <= 0.015


@pytest.mark.slow
@pytest.mark.parametrize("which", ["true", "degraded"])
def test_interval_covers_and_is_not_inflated(batch, which):
    t = batch[which]
    assert np.mean(t.covered) >= 0.90
    # errors in units of the stated sigma: about 1 when the interval is calibrated;
    # far below 1 would mean an interval wider than needed
    rms_z = float(np.sqrt(np.mean(np.square(t.z))))
    assert 0.6 <= rms_z <= 1.3
    assert np.median(t.width) < 0.01


@pytest.mark.slow
def test_clearly_better_than_the_quasi_static_baseline(batch):
    fit, base = batch["degraded"], batch["baseline"]
    assert np.median(fit.err) < 0.5 * np.median(base.err)
    assert np.max(fit.err) < 0.5 * np.max(base.err)
    assert np.mean(fit.covered) >= np.mean(base.covered)
    assert np.median(fit.width) < np.median(base.width)

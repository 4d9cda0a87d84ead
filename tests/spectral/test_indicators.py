"""CMV, RMV, CCV and the lift-off indicator on linear and lift-off data."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.recording import PassWindow
from pipeline.results.tracking import ORDERS, Excitation, OrderAmplitudes
from pipeline.spectral import indicators
from pipeline.tracking import order_amplitudes, track_excitation
from tests.tracking.fixtures import paper_machine
from tests.tracking.sample_truth import LINEAR_SAMPLES, available, load


def synthetic(amps):
    n = 100
    t = np.arange(n) * 0.01
    drum = np.tile(np.asarray(amps, dtype=complex), (n, 1))
    orders = OrderAmplitudes(t, ORDERS, drum, None, None, np.ones(n, bool), 1.1)
    ex = Excitation(t, np.full(n, 264.0), np.full(n, 0.1), np.zeros(n), 264.0 * t,
                    np.ones(n, bool), 0.03, 0.002)
    return orders, ex, PassWindow(1, 0.0, 1.0, None, (0.0, 1.0), None)


def test_definitions():
    amps = [0.6, 60.0, 1.2, 3.0 * np.exp(1j), 0.3, 0.9]  # orders 0.5 ... 3
    ind = indicators(*synthetic(amps), paper_machine())
    assert ind.cmv_steady == pytest.approx(300 * 3.0 / 60.0)
    assert ind.rmv_steady == pytest.approx(300 * 0.6 / 60.0)
    assert ind.ccv_steady == pytest.approx(100 * (0.6 + 1.2 + 3.0 + 0.3 + 0.9) / (0.6 + 60.0))
    # harmonics of 26 % of the static load read as lift-off: partial uplift with
    # 28 % of the steady time in the air gives 22 % (method notes)
    assert ind.liftoff.all()
    # under 0.08 of the static load the drum is judged on the soil
    quiet = indicators(*synthetic([0.15, 60.0, 0.3, 0.75 * np.exp(1j), 0.075, 0.225]),
                       paper_machine())
    assert not quiet.liftoff.any()


def test_strong_distortion_with_large_downward_peak_fires():
    # a drum acceleration distorted as by a clipped contact force: with m1 = 2000
    # kg and W = 45.8 kN the harmonics are ~0.9 W, the downward peak ~4 W / m1
    amps = [30.0, 80.0, 8.0, 10.0, 5.0, 3.0]
    ind = indicators(*synthetic(amps), paper_machine())
    assert ind.liftoff.all() and ind.liftoff_fraction == 1.0 and ind.liftoff_first_s == 0.0
    # distorted as much (60 % of W) but never falling faster than W / m1 = 22.9 m/s^2
    ind = indicators(*synthetic([6.0, 3.0, 3.0, 3.0, 1.5, 0.5]), paper_machine())
    assert not ind.liftoff.any()


def test_linear_logs_stay_quiet(linear_tracked, stiff_linear_tracked):
    for tr in (linear_tracked, stiff_linear_tracked):
        assert tr.sim.contact_force_n.min() < 0  # a real drum would have jumped
        ind = indicators(tr.orders, tr.excitation, tr.sim.window, tr.sim.machine)
        print(f"\n{tr.sim.recording.source}: CMV {ind.cmv_steady:.2f}, RMV "
              f"{ind.rmv_steady:.2f}, CCV {ind.ccv_steady:.2f}, lift-off frames "
              f"{int(ind.liftoff.sum())}")
        assert not ind.liftoff.any()
        assert ind.liftoff_first_s is None and ind.liftoff_fraction == 0.0
        assert ind.cmv_steady < 1.0 and ind.rmv_steady < 1.0 and ind.ccv_steady < 1.0
        assert np.isnan(ind.cmv[~tr.excitation.vibrating]).all()


def test_liftoff_simulation_fires(liftoff_tracked):
    tr = liftoff_tracked
    ind = indicators(tr.orders, tr.excitation, tr.sim.window, tr.sim.machine)
    lifted = tr.sim.contact_force_n <= 0.0
    first_true = float(tr.sim.t_s[np.argmax(lifted)])
    print(f"\nunilateral k1=6e7: CMV {ind.cmv_steady:.1f}, RMV {ind.rmv_steady:.1f}, "
          f"CCV {ind.ccv_steady:.1f}, lift-off in {100 * ind.liftoff_fraction:.0f} % of the "
          f"steady frames, first at {ind.liftoff_first_s:.2f} s (true {first_true:.2f} s)")
    assert tr.sim.lifted_s > 1.0
    assert ind.liftoff_fraction > 0.9
    assert abs(ind.liftoff_first_s - first_true) < 0.5
    assert ind.cmv_steady > 5.0 and ind.ccv_steady > 10.0


def test_samples_fire_only_on_liftoff():
    names = [n for n in (*LINEAR_SAMPLES, "liftoff.mcap") if available(n)]
    if not names:
        pytest.skip("samples not generated")
    for name in names:
        log = load(name)
        exs = track_excitation(log.recording, log.windows)
        for w, ex, p in zip(log.windows, exs, log.truth["passes"], strict=True):
            o = order_amplitudes(log.recording, w, ex)
            ind = indicators(o, ex, w, log.recording.machine)
            print(f"\n{name} pass {p['index']}: CMV {ind.cmv_steady:.2f} RMV "
                  f"{ind.rmv_steady:.2f} CCV {ind.ccv_steady:.2f}; lift-off first "
                  f"{ind.liftoff_first_s} (true {p['first_lift_off_s']}), steady fraction "
                  f"{ind.liftoff_fraction:.2f}")
            if p["lifts_off"]:
                assert ind.liftoff_fraction > 0.9
                assert abs(ind.liftoff_first_s - p["first_lift_off_s"]) < 0.5
            else:
                assert not ind.liftoff.any()

"""Order amplitudes and chassis motion against the model's steady response."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.model import steady_response
from pipeline.recording import FLAG_DROPPED, Channel
from pipeline.tracking import chassis_motion, order_amplitudes

from .conftest import run_chain
from .fixtures import linear_pass
from .sample_truth import LINEAR_SAMPLES, available, load


def steady_frames(tr, margin_s=1.0):
    w = tr.sim.window
    t = tr.orders.t_s
    return (t >= w.steady[0] + margin_s) & (t < w.steady[1] - 0.5) & tr.orders.valid


def test_order1_amplitude_and_phase_in_steady_operation(linear_tracked):
    tr = linear_tracked
    st = steady_frames(tr)
    w_true, _ = tr.sim.profile.speed(tr.orders.t_s[st])
    truth = tr.sim.steady_truth(w_true)
    j = tr.orders.order_index(1.0)
    rel = {}
    for name, arr, point in (("drum", tr.orders.drum_mps2, "drum"),
                             ("front", tr.orders.front_mps2, "front"),
                             ("rear", tr.orders.rear_mps2, "rear")):
        e = np.abs(arr[st, j]) / np.abs(truth.accel(point)) - 1.0
        rel[name] = (np.max(np.abs(e)), np.sqrt(np.mean(e**2)))
    ch = tr.chassis
    dphase = np.degrees(np.angle((ch.x_m[st] / ch.x1_m[st]) / (truth.x_m / truth.x1_m)))
    dpitch = np.degrees(np.angle((ch.phi_rad[st] / ch.x1_m[st]) / (truth.phi_rad / truth.x1_m)))
    ex1 = np.abs(ch.x1_m[st]) / np.abs(truth.x1_m) - 1.0
    print(f"\norder-1 amplitude error, max / RMS: drum {100 * rel['drum'][0]:.3f} / "
          f"{100 * rel['drum'][1]:.3f} %, front {100 * rel['front'][0]:.2f} / "
          f"{100 * rel['front'][1]:.2f} %, rear {100 * rel['rear'][0]:.2f} / "
          f"{100 * rel['rear'][1]:.2f} %; x1 {100 * np.max(np.abs(ex1)):.3f} %; "
          f"drum-chassis phase error max {np.max(np.abs(dphase)):.2f} deg, "
          f"drum-pitch {np.max(np.abs(dpitch)):.2f} deg")
    assert rel["drum"][0] < 0.01
    assert rel["front"][1] < 0.01 and rel["rear"][1] < 0.01  # frame sensors: noise-limited
    assert np.max(np.abs(ex1)) < 0.01  # displacement by /omega^2
    assert np.max(np.abs(dphase)) < 2.0
    assert np.max(np.abs(dpitch)) < 2.0


def test_convention_and_harmonic_phase():
    """a(t) = Im(A exp(i k theta)): an added order-2 tone of known complex
    amplitude is found with its magnitude, and with its phase relative to
    order 1 (``arg A_2 - 2 arg A_1`` does not depend on theta's offset)."""
    sim = linear_pass(seed=7)
    a2 = 3.0 * np.exp(1j * 0.7)
    drum = sim.recording.channels["drum_accel"]
    extra = np.imag(a2 * np.exp(2j * sim.theta)) * (sim.omega > 200)
    chans = {**sim.recording.channels,
             "drum_accel": dataclasses.replace(drum, values=drum.values + extra.astype(np.float32))}
    tr = run_chain(dataclasses.replace(sim, recording=dataclasses.replace(sim.recording,
                                                                          channels=chans)))
    st = steady_frames(tr)
    w_true, _ = sim.profile.speed(tr.orders.t_s[st])
    a1_true = sim.steady_truth(w_true).accel("drum")
    A1 = tr.orders.drum_mps2[st, tr.orders.order_index(1.0)]
    A2 = tr.orders.drum_mps2[st, tr.orders.order_index(2.0)]
    # the accelerometer's white noise alone reads ~0.035 m/s^2 (1.2 % of the
    # tone) at order 2 in this bandwidth: by linearity, the tone is what the
    # same excitation reads with it minus without it
    base = order_amplitudes(sim.recording, sim.window, tr.excitation)
    A2_tone = A2 - base.drum_mps2[st, base.order_index(2.0)]
    assert np.allclose(np.abs(A2_tone), 3.0, rtol=0.01)
    assert np.median(np.abs(np.abs(A2) / 3.0 - 1.0)) < 0.01
    rel = np.angle(A2 / A1**2 * (a1_true**2 / a2))
    assert np.max(np.abs(rel)) < np.radians(1.0)


def test_invalid_samples_do_not_leak(linear_tracked):
    sim = linear_tracked.sim
    drum = sim.recording.channels["drum_accel"]
    i0, i1 = drum.index_of(7.0), drum.index_of(7.2)
    vals = drum.values.copy()
    flags = drum.flags.copy()
    vals[i0:i1] = 1e6  # garbage the flags disown
    flags[i0:i1] = FLAG_DROPPED
    bad = Channel(drum.name, drum.t0_s, drum.rate_hz, vals, flags)
    rec = dataclasses.replace(sim.recording,
                              channels={**sim.recording.channels, "drum_accel": bad})
    ex = linear_tracked.excitation
    orders = order_amplitudes(rec, sim.window, ex)
    t = orders.t_s
    assert not orders.valid[(t > 7.0) & (t < 7.2)].any()
    good = orders.valid & (t > 5.0) & (t < 11.0)
    assert good.sum() > 400
    w_true, _ = sim.profile.speed(t[good])
    a1 = np.abs(orders.drum_mps2[good, orders.order_index(1.0)])
    e = a1 / np.abs(sim.steady_truth(w_true).accel("drum")) - 1.0
    assert np.max(np.abs(e)) < 0.01
    # the harmonics next to the gap stay at the noise floor (no leak of order 1)
    a2 = np.abs(orders.drum_mps2[good, orders.order_index(2.0)])
    assert np.max(a2) < 0.01 * np.min(a1)


def test_chassis_formulas(linear_tracked):
    tr = linear_tracked
    o, m = tr.orders, tr.sim.machine
    j = o.order_index(1.0)
    ok = tr.excitation.vibrating
    w = tr.excitation.omega_rad_s[ok]
    u2, u3 = o.front_mps2[ok, j] / -(w**2), o.rear_mps2[ok, j] / -(w**2)
    assert np.allclose(tr.chassis.x_m[ok] - m.a_m * tr.chassis.phi_rad[ok], u2, equal_nan=True)
    assert np.allclose(tr.chassis.x_m[ok] + m.b_m * tr.chassis.phi_rad[ok], u3, equal_nan=True)
    assert np.all(np.isnan(tr.chassis.x1_m[~ok]))


def test_missing_frame_channel_gives_no_chassis(linear_tracked):
    sim, ex = linear_tracked.sim, linear_tracked.excitation
    chans = {k: v for k, v in sim.recording.channels.items() if k != "frame_rear_accel"}
    rec = dataclasses.replace(sim.recording, channels=chans)
    o = order_amplitudes(rec, sim.window, ex)
    ch = chassis_motion(o, ex, sim.machine)
    assert o.rear_mps2 is None and ch.x_m is None and ch.phi_rad is None
    assert np.isfinite(ch.x1_m[o.valid]).all()


@pytest.mark.parametrize("name", LINEAR_SAMPLES)
def test_samples_order1_against_truth(name):
    if not available(name):
        pytest.skip(f"{name} not generated")
    from pipeline.tracking import track_excitation

    log = load(name)
    exs = track_excitation(log.recording, log.windows)
    for w, ex, p in zip(log.windows, exs, log.truth["passes"], strict=True):
        o = order_amplitudes(log.recording, w, ex)
        ch = chassis_motion(o, ex, log.recording.machine)
        t = o.t_s
        st = (t >= w.steady[0] + 1.0) & (t < w.steady[1] - 0.5) & o.valid
        truth = steady_response(log.recording.machine, p["k1_n_per_m"], log.omega(t[st]),
                                p["c1_ns_per_m"])
        e = np.abs(o.drum_mps2[st, o.order_index(1.0)]) / np.abs(truth.accel("drum")) - 1.0
        ph = np.degrees(np.angle((ch.x_m[st] / ch.x1_m[st]) / (truth.x_m / truth.x1_m)))
        ph = ph[np.isfinite(ph)]
        print(f"\n{name} pass {p['index']}: drum order-1 amplitude error max "
              f"{100 * np.max(np.abs(e)):.3f} %, drum-chassis phase error max "
              f"{np.max(np.abs(ph)):.2f} deg")
        assert np.max(np.abs(e)) < 0.01
        assert np.max(np.abs(ph)) < 2.0

"""k1 accuracy and interval coverage against an integrator the fit does not share.

The project's simulator and the fit both rest on ``pipeline.model.linear_response``
(modal first-order hold): a test built on one and checked by the other could
pass with a shared error (an "inverse crime"). Here each pass is integrated by
``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) on the 3-DOF equations
written out below from the masses, stiffnesses and dampings alone, with the
drive in closed form (raised-cosine ramps, the phase their exact integral).
Sensors are modelled here too (white noise, bias, a lagged 1-rpm pickup), the
log is written by the MCAP writer and read back by ``analyze_file``: the whole
chain, reader to fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pipeline.chain import analyze_file, single_threaded_blas
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine
from pipeline.recording import Channel, PassMarker, Recording, SpeedSeries
from pipeline.simulate.samples import heavy_roller, paper_damped

N_PASSES = 12
RATE_HZ = 1000.0
IDLE_S, STEADY_S = 2.0, 5.0


def matrices(m: Machine, k1: float, c1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, K, C of q = [x1, x, phi], written out from the corrected paper model."""
    M = np.array([[m.m1_kg, 0.0, 0.0], [0.0, m.m2_kg, m.m23_kgm], [0.0, m.m23_kgm, m.m3_kgm2]])
    A = np.array([[1.0, 0.0, 0.0], [-1.0, 1.0, -m.a_m], [0.0, 1.0, m.b_m]])
    K = A.T @ np.diag([k1, m.k2_n_per_m, m.k3_n_per_m]) @ A
    C = A.T @ np.diag([c1, m.c2_ns_per_m, m.c3_ns_per_m]) @ A
    return M, K, C


@dataclass(frozen=True)
class Profile:
    """Idle, raised-cosine run-up, steady, raised-cosine run-down, idle."""

    omega_op: float
    t_up: float
    t_down: float

    @property
    def edges(self) -> tuple[float, float, float, float]:
        t1 = IDLE_S
        t2 = t1 + self.t_up
        t3 = t2 + STEADY_S
        return t1, t2, t3, t3 + self.t_down

    @property
    def duration_s(self) -> float:
        return self.edges[3] + IDLE_S

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """omega (rad/s), domega/dt (rad/s^2), theta (rad) in closed form."""
        t = np.asarray(t, float)
        t1, t2, t3, t4 = self.edges
        w_op, tu, td = self.omega_op, self.t_up, self.t_down
        su = np.clip((t - t1) / tu, 0.0, 1.0)
        sd = np.clip((t - t3) / td, 0.0, 1.0)
        up, st, dn = (t >= t1) & (t < t2), (t >= t2) & (t < t3), (t >= t3) & (t < t4)
        w = np.where(up, 0.5 * w_op * (1 - np.cos(np.pi * su)), 0.0)
        w = np.where(st, w_op, w)
        w = np.where(dn, 0.5 * w_op * (1 + np.cos(np.pi * sd)), w)
        dw = np.where(up, 0.5 * w_op * np.pi / tu * np.sin(np.pi * su), 0.0)
        dw = np.where(dn, -0.5 * w_op * np.pi / td * np.sin(np.pi * sd), dw)
        th_up = 0.5 * w_op * tu * (su - np.sin(np.pi * su) / np.pi)
        th_st = w_op * np.clip(t - t2, 0.0, STEADY_S)
        th_dn = 0.5 * w_op * td * (sd + np.sin(np.pi * sd) / np.pi)
        return w, dw, th_up + th_st + th_dn


def integrate(machine: Machine, k1: float, c1: float, prof: Profile,
              t_out: np.ndarray) -> np.ndarray:
    """Point accelerations (n, 3) at drum, front, rear from DOP853."""
    M, K, C = matrices(machine, k1, c1)
    Minv = np.linalg.inv(M)
    e1 = np.array([1.0, 0.0, 0.0])
    # first-order form z' = S z + g F(t)
    S = np.block([[np.zeros((3, 3)), np.eye(3)], [-Minv @ K, -Minv @ C]])
    g = np.concatenate([np.zeros(3), Minv[:, 0]])
    t1, t2, t3, t4 = prof.edges
    w_op, m0r = prof.omega_op, machine.m0r_kgm

    def force(t: float) -> float:
        # the drive in closed form, scalar (the integrator calls it ~10^6 times)
        if t < t1 or t >= t4:
            return 0.0
        if t < t2:
            s = (t - t1) / prof.t_up
            w = 0.5 * w_op * (1 - math.cos(math.pi * s))
            dw = 0.5 * w_op * math.pi / prof.t_up * math.sin(math.pi * s)
            th = 0.5 * w_op * prof.t_up * (s - math.sin(math.pi * s) / math.pi)
        elif t < t3:
            w, dw = w_op, 0.0
            th = 0.5 * w_op * prof.t_up + w_op * (t - t2)
        else:
            s = (t - t3) / prof.t_down
            w = 0.5 * w_op * (1 + math.cos(math.pi * s))
            dw = -0.5 * w_op * math.pi / prof.t_down * math.sin(math.pi * s)
            th = (0.5 * w_op * prof.t_up + w_op * STEADY_S
                  + 0.5 * w_op * prof.t_down * (s + math.sin(math.pi * s) / math.pi))
        return m0r * (w * w * math.sin(th) - dw * math.cos(th))

    def rhs(t, z):
        return S @ z + g * force(t)

    sol = solve_ivp(rhs, (0.0, float(t_out[-1])), np.zeros(6), method="DOP853", rtol=1e-10,
                    atol=1e-12, t_eval=t_out)
    assert sol.success, sol.message
    q, qd = sol.y[:3].T, sol.y[3:].T
    w, dw, th = prof.at(t_out)
    f = machine.m0r_kgm * (w**2 * np.sin(th) - dw * np.cos(th))
    qdd = (f[:, None] * e1[None, :] - q @ K.T - qd @ C.T) @ Minv.T
    a, b = machine.a_m, machine.b_m
    return np.stack([qdd[:, 0], qdd[:, 1] - a * qdd[:, 2], qdd[:, 1] + b * qdd[:, 2]], axis=1)


@dataclass(frozen=True)
class Draw:
    heavy: bool
    k1: float
    zeta: float
    op_ratio: float
    t_up: float
    t_down: float
    noise: float
    lag_s: float
    seed: int


def _draws() -> list[Draw]:
    rng = np.random.default_rng(777)
    return [Draw(bool(i % 4 == 3), float(np.exp(rng.uniform(np.log(1e7), np.log(8e7)))),
                 float(rng.uniform(0.08, 0.3)), float(rng.uniform(1.5, 2.3)),
                 float(rng.uniform(2.0, 4.5)), float(rng.uniform(2.0, 4.5)),
                 float(rng.uniform(0.05, 0.5)), float(rng.uniform(0.02, 0.06)), 3000 + i)
            for i in range(N_PASSES)]


def _recording(d: Draw) -> tuple[Recording, Machine]:
    from pipeline.model import omega_n3

    machine = heavy_roller() if d.heavy else paper_damped()
    c1 = 2.0 * d.zeta * np.sqrt(d.k1 * machine.m1_kg)
    prof = Profile(d.op_ratio * omega_n3(machine, d.k1), d.t_up, d.t_down)
    n = int(prof.duration_s * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    acc = integrate(machine, d.k1, c1, prof, t)
    rng = np.random.default_rng(d.seed)
    noise = np.array([d.noise, 0.02, 0.02])
    bias = np.array([0.05, -0.03, 0.02])
    acc = acc + bias + noise * rng.standard_normal(acc.shape)
    names = ("drum_accel", "frame_front_accel", "frame_rear_accel")
    channels = {nm: Channel(nm, 0.0, RATE_HZ, acc[:, j].astype(np.float32),
                            np.zeros(n, np.uint8), sensor=f"{nm}-ivp")
                for j, nm in enumerate(names)}
    tp = np.arange(int(prof.duration_s * 50.0)) / 50.0
    w_p = prof.at(tp - d.lag_s)[0] * 60.0 / (2.0 * np.pi)
    rpm = np.where(w_p > 0, np.maximum(np.round(w_p + rng.normal(0.0, 1.0, tp.size)), 0.0), 0.0)
    t1, _, _, t4 = prof.edges
    rec = Recording(source="ivp.mcap", path="", sha256="", format="mcap",
                    t0_ns=1_780_300_800_000_000_000, machine=machine,
                    machine_source="test", channels=channels, speed=SpeedSeries(tp, rpm),
                    pass_markers=[PassMarker(t1 - 0.5, 1, "start"),
                                  PassMarker(t4 + 0.5, 1, "end")])
    return rec, machine


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    single_threaded_blas()
    folder = tmp_path_factory.mktemp("ivp")
    out = []
    print(f"\nk1 against DOP853 ground truth ({N_PASSES} passes, full chain)")
    print(f"{'pass':>4s} {'machine':7s} {'k1':>9s} {'zeta':>5s} {'ratio':>5s} {'up s':>5s} "
          f"{'status':17s} {'err %':>8s} {'width %':>8s} covered")
    for i, d in enumerate(_draws()):
        rec, _ = _recording(d)
        path = folder / f"ivp{i}.mcap"
        write_mcap(path, rec)
        fr = analyze_file(str(path))
        assert fr.status == "read", fr.reason
        assert len(fr.passes) == 1
        row = fr.passes[0].result.row
        k1, lo, hi = (float(row[c]) for c in ("k1_n_per_m", "k1_low_n_per_m",
                                                "k1_high_n_per_m"))
        err = k1 / d.k1 - 1.0
        cov = bool(lo <= d.k1 <= hi)
        out.append((row["status"], err, cov, (hi - lo) / d.k1))
        print(f"{i:4d} {'heavy' if d.heavy else 'paper':7s} {d.k1:9.3g} {d.zeta:5.2f} "
              f"{d.op_ratio:5.2f} {d.t_up:5.2f} {row['status']:17s} {100 * err:+8.3f} "
              f"{100 * (hi - lo) / d.k1:8.3f} {cov}")
    errs = np.abs([o[1] for o in out])
    print(f"median |err| {100 * np.median(errs):.3f} %, worst {100 * np.max(errs):.3f} %, "
          f"coverage {100 * np.mean([o[2] for o in out]):.0f} %")
    return out


def test_integrator_agrees_with_the_model_at_steady_state():
    # the independent integrator itself, against the steady-state phasor solution
    from pipeline.model import steady_response

    m = paper_damped()
    k1, c1 = 3e7, 2.0 * 0.15 * np.sqrt(3e7 * m.m1_kg)
    prof = Profile(200.0, 1.0, 1.0)
    t = np.linspace(IDLE_S + 1.0 + 4.0, IDLE_S + 1.0 + 4.2, 201)
    acc = integrate(m, k1, c1, prof, t)
    x = steady_response(m, k1, np.array([200.0]), c1).x1_m[0]
    _, _, th = prof.at(t)
    expect = np.imag(-(200.0**2) * x * np.exp(1j * th))
    assert np.max(np.abs(acc[:, 0] - expect)) < 1e-4 * np.max(np.abs(expect))


@pytest.mark.slow
def test_k1_against_independent_integrator(outcomes):
    statuses = [o[0] for o in outcomes]
    assert statuses.count("ok") == len(outcomes), statuses
    errs = np.abs([o[1] for o in outcomes])
    assert np.median(errs) <= 0.003
    assert np.max(errs) <= 0.015
    assert np.mean([o[2] for o in outcomes]) >= 0.8

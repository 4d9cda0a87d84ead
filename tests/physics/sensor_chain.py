"""The sensors as they are: a drum accelerometer on a resonant bracket and a
logger's Butterworth low-pass, applied to the independent simulator's
accelerations, sharing no code with the pipeline's correction.

The bracket is its own ODE: the sensor's mass moves ``z`` relative to the
drum, ``z'' + (w_s / Q) z' + w_s^2 z = -a_drum``, and reads its absolute
acceleration ``a_drum + z'' = -(w_s / Q) z' - w_s^2 z``. The low-pass is a
cascade of sections written from its poles ``w_c exp(i pi (2k + n - 1) / (2n))``:
``y'' - 2 Re(p) y' + |p|^2 y = |p|^2 u`` per conjugate pair, ``y' = -w_c (y - u)``
for the real pole of an odd order. Both are integrated by classical RK4 at the
simulator's fine rate (4 kHz), the input at the half steps by four-point
cubic interpolation, the filters at rest at the start (the passes start idle),
then decimated to the log's 1 kHz. Imports nothing from ``pipeline.model``
or ``pipeline.fit``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np

from pipeline.io.mcap.writer import write_mcap

from . import honesty_batch as hb
from . import independent as ind

#: The simulator's fine rate (Hz) and its decimation to the log's rate.
FINE_HZ = 4000.0
DECIMATE = int(FINE_HZ // hb.RATE_HZ)


def bracket_system(resonance_hz: float, q: float):
    """``(A, B, C, D)`` of the bracket: state ``[z, z']``, input ``a_drum``,
    output the sensor's absolute acceleration."""
    ws = 2.0 * math.pi * resonance_hz
    a = np.array([[0.0, 1.0], [-ws * ws, -ws / q]])
    return a, np.array([0.0, -1.0]), np.array([-ws * ws, -ws / q]), 0.0


def butterworth_system(cutoff_hz: float, order: int):
    """``(A, B, C, D)`` of the Butterworth cascade written from its poles."""
    wc = 2.0 * math.pi * cutoff_hz
    poles = [wc * np.exp(1j * math.pi * (2 * k + order - 1) / (2 * order))
             for k in range(1, order + 1)]
    sections = [("pair", p) for p in poles if p.imag > 1e-9 * wc]
    if order % 2:
        sections.append(("real", wc))
    n = sum(2 if s == "pair" else 1 for s, _ in sections)
    a = np.zeros((n, n))
    b = np.zeros(n)
    i, prev = 0, None  # prev: index of the previous section's output state
    for kind, p in sections:
        if kind == "pair":
            a0, a1 = abs(p) ** 2, -2.0 * p.real
            a[i, i + 1] = 1.0
            a[i + 1, i], a[i + 1, i + 1] = -a0, -a1
            if prev is None:
                b[i + 1] = a0
            else:
                a[i + 1, prev] += a0
            prev, i = i, i + 2
        else:
            a[i, i] = -p
            if prev is None:
                b[i] = p
            else:
                a[i, prev] += p
            prev, i = i, i + 1
    c = np.zeros(n)
    c[prev] = 1.0
    return a, b, c, 0.0


def rk4_lti(system, u: np.ndarray, h: float) -> np.ndarray:
    """Output of ``x' = A x + B u``, ``y = C x + D u`` from rest, for inputs
    ``u`` (..., n) sampled every ``h`` (s), by RK4 with cubic half steps."""
    a, b, c, d = system
    u = np.asarray(u, float)
    flat = u.reshape(-1, u.shape[-1])
    mid = np.empty_like(flat)
    mid[:, 1:-2] = (-flat[:, :-3] + 9 * flat[:, 1:-2] + 9 * flat[:, 2:-1] - flat[:, 3:]) / 16
    mid[:, 0] = 0.5 * (flat[:, 0] + flat[:, 1])
    mid[:, -2] = 0.5 * (flat[:, -2] + flat[:, -1])
    mid[:, -1] = flat[:, -1]
    x = np.zeros((flat.shape[0], a.shape[0]))
    y = np.empty_like(flat)
    at = a.T

    def f(xx, uu):
        return xx @ at + uu[:, None] * b

    for j in range(flat.shape[1]):
        y[:, j] = x @ c + d * flat[:, j]
        u0, um, u1 = flat[:, j], mid[:, j], flat[:, min(j + 1, flat.shape[1] - 1)]
        k1 = f(x, u0)
        k2 = f(x + 0.5 * h * k1, um)
        k3 = f(x + 0.5 * h * k2, um)
        k4 = f(x + h * k3, u1)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    return y.reshape(u.shape)


def through_sensors(accel: np.ndarray, rate_hz: float, bracket=None, lowpass=None):
    """Point accelerations (B, n, 3) as the sensors read them: the bracket
    ``(f_s, Q)`` on the drum (channel 0), the low-pass ``(f_c, order)`` on all."""
    out = np.array(accel, float)
    h = 1.0 / rate_hz
    if bracket is not None:
        out[:, :, 0] = rk4_lti(bracket_system(*bracket), out[:, :, 0], h)
    if lowpass is not None:
        moved = np.moveaxis(out, 2, 1)  # (B, 3, n)
        out = np.moveaxis(rk4_lti(butterworth_system(*lowpass), moved, h), 1, 2)
    return out


def simulate_chain_logs(plans, bracket=None, lowpass=None):
    """:func:`honesty_batch.simulate_logs` with the sensors in the way."""
    rollers, soils, drives, where = [], [], [], []
    for li, lp in enumerate(plans):
        r = ind.TrueRoller.of(hb.machine_file(lp.machine), **lp.factors)
        for pi, pp in enumerate(lp.passes):
            d = ind.PassDrive(pp.omega_op, pp.t_up, pp.t_steady, pp.t_down)
            soils.append(ind.Soil(pp.k1, pp.zeta, pp.gradient, pp.spot_depth,
                                  unilateral=pp.unilateral))
            rollers.append(r)
            drives.append(d)
            where.append((li, pi))
    fine = ind.simulate_batch(rollers, soils, drives, FINE_HZ, substeps=1)
    acc = through_sensors(fine.accel_mps2, FINE_HZ, bracket, lowpass)[:, ::DECIMATE]
    res = ind.BatchResult(fine.t_s[::DECIMATE], acc, fine.lifted_fraction_steady,
                          fine.lifted_fraction_sweep)
    out = []
    for li, lp in enumerate(plans):
        idx = [b for b, w in enumerate(where) if w[0] == li]
        out.append(hb._assemble(lp, [rollers[b] for b in idx], [soils[b] for b in idx],
                                [drives[b] for b in idx], res, idx))
    return out


def write_chain_logs(folder: Path, plans, bracket=None, lowpass=None) -> dict:
    """Each log twice: ``<name>-declared.mcap`` (the machine file names the
    sensors' response) and ``<name>-plain.mcap`` (it does not); per log name,
    ``{"declared": path, "plain": path, "truth": [...]}``. Cached by a hash
    of the generators and the arguments."""
    folder.mkdir(parents=True, exist_ok=True)
    h = hashlib.sha256(hb.generator_hash().encode() + Path(__file__).read_bytes())
    h.update(repr((plans, bracket, lowpass)).encode())
    index = folder / f"chain-{h.hexdigest()[:16]}.json"
    if index.is_file():
        stored = json.loads(index.read_text())
        if all((folder / v[k]).is_file() for v in stored.values() for k in ("declared", "plain")):
            return {n: {**v, "declared": folder / v["declared"], "plain": folder / v["plain"]}
                    for n, v in stored.items()}
    keys = {}
    if bracket is not None:
        keys.update(drum_sensor_resonance_hz=float(bracket[0]), drum_sensor_q=float(bracket[1]))
    if lowpass is not None:
        keys.update(logger_lowpass_hz=float(lowpass[0]), logger_lowpass_order=float(lowpass[1]))
    stored = {}
    for lp, (rec, truth) in zip(plans, simulate_chain_logs(plans, bracket, lowpass),
                                strict=True):
        names = {}
        for kind, machine in (("declared", dataclasses.replace(rec.machine, **keys)),
                              ("plain", rec.machine)):
            name = f"{lp.name}-{kind}.mcap"
            write_mcap(folder / name, dataclasses.replace(rec, source=name, machine=machine))
            names[kind] = name
        stored[lp.name] = {**names, "truth": truth}
    index.write_text(json.dumps(stored))
    return write_chain_logs(folder, plans, bracket, lowpass)

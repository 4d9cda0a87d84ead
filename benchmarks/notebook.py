"""A notebook-style baseline: what an engineer would write in an afternoon.

``python -m benchmarks.notebook LOG.mcap OUT.csv`` decodes the log with the
``mcap`` library (protobuf or JSON), demodulates the drum and frame
accelerometers at the speed pickup's frequency in 0.1 s windows, and fits the
damped 3-DOF steady-state response of each marked pass with
:func:`scipy.optimize.least_squares` (soil stiffness ``k1`` and damping
``c1``). It writes one CSV row per pass and nothing else: no damage handling,
no excitation tracker (the pickup's speed is taken at face value, lag and
all), no uncertainty, no viewer, no report.

It is written to be fast where a careful notebook would be (numpy throughout,
one vectorized frequency response per residual call, the library's fastest
reader), so the benchmark's ratio against it is a fair one. It uses nothing
from ``pipeline``: the model matrices come from the log's ``roller``
metadata record.
"""

from __future__ import annotations

import csv
import json
import sys
import time
from collections.abc import Callable

import numpy as np
from mcap.decoder import DecoderFactory
from mcap.reader import NonSeekingReader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from scipy.optimize import least_squares

ACCEL = ("/drum/accel", "/frame/front/accel", "/frame/rear/accel")
SPEED = "/vibrator/speed"
PASS = "/pass/event"
WINDOW_S = 0.1
#: Windows whose pickup speed is below this share of the pass's top speed are skipped.
MIN_SPEED_SHARE = 0.5


class _Json(DecoderFactory):
    def decoder_for(self, message_encoding, schema) -> Callable | None:
        return json.loads if message_encoding == "json" else None


def _get(obj, name):
    return obj[name] if isinstance(obj, dict) else getattr(obj, name)


def decode(path: str) -> dict:
    """Samples per accelerometer topic, speed samples, pass events and machine metadata.

    Returns
    -------
    dict
        ``t0_ns``, ``rate_hz`` (of the drum), ``accel`` (topic to float64 array
        of m/s^2, NaN where invalid), ``speed`` ((n, 2): t_ns, rpm),
        ``passes`` (list of (start_ns, end_ns)), ``machine`` (str to float).
    """
    blocks: dict[str, list] = {t: [] for t in ACCEL}
    speed: list[tuple[int, float]] = []
    events: list[tuple[int, int, str]] = []
    first = {}
    rate = {}
    with open(path, "rb") as fh:
        reader = NonSeekingReader(fh, decoder_factories=[_Json(), ProtobufDecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=False):
            topic = channel.topic
            if topic in blocks:
                blocks[topic].append((_get(msg, "t0_ns"), _get(msg, "samples")))
                rate.setdefault(topic, _get(msg, "rate_hz"))
            elif topic == SPEED:
                speed.append((_get(msg, "t_ns"), _get(msg, "rpm")))
            elif topic == PASS:
                events.append((_get(msg, "t_ns"), _get(msg, "pass"), _get(msg, "event")))
    with open(path, "rb") as fh:
        meta = {}
        for rec in NonSeekingReader(fh).iter_metadata():
            if rec.name == "roller":
                meta = dict(rec.metadata)
    accel = {}
    for topic, bl in blocks.items():
        bl.sort(key=lambda b: b[0])
        first[topic] = bl[0][0]
        # JSON's null (an invalid sample) becomes NaN in a float array
        accel[topic] = np.concatenate([np.asarray(s, dtype=float) for _, s in bl])
    starts = {p: t for t, p, e in events if e == "start"}
    passes = sorted((starts[p], t) for t, p, e in events if e == "end" and p in starts)
    machine = {k: float(v) for k, v in meta.items() if k != "machine_id"}
    return {"t0_ns": first, "rate_hz": rate, "accel": accel, "passes": passes,
            "speed": np.array(sorted(speed), float), "machine": machine}


def demodulate(a: np.ndarray, t_s: np.ndarray, omega: np.ndarray, n_win: int) -> np.ndarray:
    """Complex amplitude (m/s^2) of ``a`` at ``omega`` (rad/s) per window of ``n_win`` samples."""
    dt = t_s[1] - t_s[0]
    phase = np.cumsum(omega) * dt
    z = a * np.exp(-1j * phase)
    n = (a.size // n_win) * n_win
    return 2.0 * np.nanmean(z[:n].reshape(-1, n_win), axis=1)


def model_amplitudes(m: dict, k1: float, c1: float, w: np.ndarray) -> np.ndarray:
    """|acceleration| (m/s^2) at drum, front and rear points: the damped 3-DOF steady state."""
    M = np.array([[m["m1_kg"], 0, 0], [0, m["m2_kg"], m["m23_kgm"]],
                  [0, m["m23_kgm"], m["m3_kgm2"]]])
    A = np.array([[1.0, 0, 0], [-1.0, 1, -m["a_m"]], [0, 1, m["b_m"]]])
    K = A.T @ np.diag([k1, m["k2_n_per_m"], m["k3_n_per_m"]]) @ A
    C = A.T @ np.diag([c1, m.get("c2_ns_per_m", 0.0), m.get("c3_ns_per_m", 0.0)]) @ A
    Z = K[None] - (w**2)[:, None, None] * M + 1j * w[:, None, None] * C
    f = np.zeros((w.size, 3, 1), complex)
    f[:, 0, 0] = m["m0r_kgm"] * w**2
    q = np.linalg.solve(Z, f)[..., 0]
    S = np.array([[1.0, 0, 0], [0, 1, -m["a_m"]], [0, 1, m["b_m"]]])
    return np.abs(q @ S.T) * (w**2)[:, None]


def fit_pass(data: dict, start_ns: int, end_ns: int) -> dict:
    """``k1`` (N/m) and ``c1`` (N s/m) of one pass from its 0.1 s demodulated windows."""
    drum = ACCEL[0]
    rate = data["rate_hz"][drum]
    t0 = data["t0_ns"][drum]
    i0 = max(0, int((start_ns - t0) * 1e-9 * rate))
    i1 = int((end_ns - t0) * 1e-9 * rate)
    t_s = (t0 + (np.arange(i0, i1) / rate) * 1e9) * 1e-9
    sp = data["speed"]
    omega = np.interp(t_s, sp[:, 0] * 1e-9, sp[:, 1]) * 2 * np.pi / 60
    n_win = int(round(WINDOW_S * rate))
    amps = np.stack([np.abs(demodulate(data["accel"][tp][i0:i1], t_s, omega, n_win))
                     for tp in ACCEL], axis=1)
    w = omega[: amps.shape[0] * n_win].reshape(-1, n_win).mean(axis=1)
    keep = (w > MIN_SPEED_SHARE * w.max()) & np.all(np.isfinite(amps), axis=1)
    w, amps = w[keep], amps[keep]
    scale = np.median(amps, axis=0)

    def resid(p):
        return ((model_amplitudes(data["machine"], 10 ** p[0], 10 ** p[1], w) - amps)
                / scale).ravel()

    best = None
    for lk in (7.0, 7.5, 8.0):  # a few starts: the amplitude surface is not convex in k1
        r = least_squares(resid, [lk, 4.5], bounds=([6.0, 2.0], [9.0, 6.5]), x_scale=1.0)
        if best is None or r.cost < best.cost:
            best = r
    return {"t_start_s": start_ns * 1e-9, "t_end_s": end_ns * 1e-9, "n_windows": int(w.size),
            "k1_n_per_m": 10 ** best.x[0], "c1_ns_per_m": 10 ** best.x[1],
            "cost": float(best.cost)}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    path, out = argv[0], argv[1]
    t = time.perf_counter()
    data = decode(path)
    rows = [{"pass": i + 1, **fit_pass(data, s, e)} for i, (s, e) in enumerate(data["passes"])]
    with open(out, "w", newline="", encoding="utf-8") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    print(f"{len(rows)} passes in {time.perf_counter() - t:.2f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Fuzz the vibrator speed values: ``python tests/fuzz/fuzz_speed_values.py -max_total_time=600``.

The bytes choose ``/vibrator/speed`` samples (times anywhere in int64: steps,
jumps back and forth, repeats; speeds NaN, infinite, 1e308, negative, any
double), the encoding and an optional ``rpm_max``, beside a plain drum
channel whose clock may step at a block (the speed times then follow it). The log goes through :func:`pipeline.io.read`; what it returns must
hold no speed it calls impossible: every speed kept is finite, >= 0 and
within the bound of :mod:`pipeline.io.limits`, in time order, and each kind
masked is named in a warning. See ``fuzz_common``.
"""

from __future__ import annotations

import fuzz_common
import numpy as np
import payloads

from pipeline.io.limits import limits_for

STEP_NS = 20_000_000  # a 50 Hz pickup


def _log(scratch, data: bytes):
    fdp, encoding, meta = payloads.start(data, "rpm_max", 10.0, 1e5)
    msgs = payloads.good_blocks("/drum/accel", n_blocks=20)
    if fdp.ConsumeBool():  # the logger's clock set back (or forward) after a block
        at = fdp.ConsumeIntInRange(1, 19)
        step = fdp.ConsumeIntInRange(payloads.INT64_MIN // 2, payloads.INT64_MAX // 2)
        for _, payload, _ in msgs[at:]:
            payload["t0_ns"] = min(max(payload["t0_ns"] + step, payloads.INT64_MIN),
                                   payloads.INT64_MAX)
    t = payloads.T0_NS
    for _ in range(fdp.ConsumeIntInRange(0, 120)):
        t = payloads.fuzzed_time(fdp, t, STEP_NS)
        msgs.append(("/vibrator/speed", {"t_ns": t, "rpm": payloads.fuzzed_value(fdp)}, 0))
    return payloads.write_log(scratch / "log.mcap", msgs, encoding, meta)


def one_input(scratch, data: bytes) -> None:
    rec = fuzz_common.read_quiet(_log(scratch, data))
    if rec.speed is None:
        return
    limit = limits_for(rec.machine).rpm[0]
    rpm = rec.speed.rpm[~np.isnan(rec.speed.rpm)]
    assert np.all(np.isfinite(rpm)) and np.all(rpm >= 0) and np.all(rpm <= limit), rpm
    assert np.all(np.diff(rec.speed.t_s) >= 0)
    assert rec.speed.t_s.shape == rec.speed.rpm.shape


if __name__ == "__main__":
    fuzz_common.run("speed_values", lambda work: [b"\x00" * 64, bytes(range(256)) * 4],
                    one_input)

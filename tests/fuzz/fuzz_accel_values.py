"""Fuzz the accelerometer payloads: ``python tests/fuzz/fuzz_accel_values.py -max_total_time=600``.

The bytes choose ``/drum/accel`` blocks: their samples (NaN, infinite, 1e30,
any float), times (steps, jumps, int64 extremes), counters, rates, and copies
from a second publisher (identical or not), plus the encoding and an
optional declared ``drum_range_mps2``. The log goes through
:func:`pipeline.io.read`; every sample it calls valid must be finite and
within the channel's bound, every flagged one NaN, and the channel no longer
than the fill budget allows. See ``fuzz_common``.
"""

from __future__ import annotations

import fuzz_common
import numpy as np
import payloads

from pipeline.io.limits import limits_for
from pipeline.io.placement import FILL_FACTOR, MAX_FILL_SAMPLES
from pipeline.recording import FLAG_CLIPPED

RATES = (1000.0, 1000.0, 1000.0, 200.0, 0.0, -1.0, float("nan"), 1e12)


def _block(fdp, k: int, t_ns: int) -> dict:
    n = fdp.ConsumeIntInRange(0, 24)
    samples = [payloads.fuzzed_value(fdp) if fdp.ConsumeIntInRange(0, 7) == 0
               else float(fdp.ConsumeIntInRange(-50, 50)) for _ in range(n)]
    seq = k if fdp.ConsumeIntInRange(0, 5) else fdp.ConsumeIntInRange(0, 2**64 - 1)
    rate = fdp.PickValueInList(list(RATES))
    return {"t0_ns": t_ns, "rate_hz": rate, "samples": samples, "seq": seq}


def _log(scratch, data: bytes):
    fdp, encoding, meta = payloads.start(data, "drum_range_mps2", 1.0, 1e6)
    msgs = payloads.good_blocks("/frame/front/accel")
    t = payloads.T0_NS
    for k in range(fdp.ConsumeIntInRange(1, 16)):
        t = payloads.fuzzed_time(fdp, t, 20_000_000)
        block = _block(fdp, k, t)
        msgs.append(("/drum/accel", block, 0))
        if fdp.ConsumeIntInRange(0, 3) == 0:  # a second publisher sends this block too
            other = dict(block, samples=[v * 0.5 for v in block["samples"]]
                         if fdp.ConsumeBool() else block["samples"])
            msgs.append(("/drum/accel", other, 1))
    return payloads.write_log(scratch / "log.mcap", msgs, encoding, meta)


def one_input(scratch, data: bytes) -> None:
    rec = fuzz_common.read_quiet(_log(scratch, data))
    limits = limits_for(rec.machine).accel_mps2
    for name, ch in rec.channels.items():
        ok = ch.flags == 0
        v = ch.values[ok]
        assert np.all(np.isfinite(v)) and np.all(np.abs(v) <= limits[name][0]), name
        # a clipped sample keeps its value (the rail); every other flag is NaN
        masked = (ch.flags & ~FLAG_CLIPPED) != 0
        assert np.all(np.isnan(ch.values[masked])), name
        assert len(ch) <= 2 * (16 * 24 + max(FILL_FACTOR * 16 * 24, MAX_FILL_SAMPLES)), name


if __name__ == "__main__":
    fuzz_common.run("accel_values", lambda work: [b"\x00" * 64, bytes(range(256)) * 4],
                    one_input)

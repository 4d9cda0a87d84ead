"""Logs whose payload values come from the fuzzer, written as another tool would.

The official ``mcap`` Writer, one channel per topic (a second publisher on a
topic when asked), payloads encoded with the contract's protobuf or JSON
schema. Values are written as given: NaN, infinities, 1e308, negative
speeds, times anywhere in int64.
"""

from __future__ import annotations

import json
from pathlib import Path

from mcap.writer import CompressionType, Writer

from pipeline.io.mcap import schemas
from pipeline.io.mcap.reader import EXPECTED_SCHEMA
from pipeline.model import Machine

T0_NS = 1_750_000_000_000_000_000
INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1
#: Values a hostile tool writes, picked besides arbitrary doubles.
ODD_VALUES = (float("nan"), float("inf"), float("-inf"), 1e308, -1e308, -3000.0, 0.0,
              5e-324, 3.4e38, 1e30, -1e9, 2500.0, 6000.0, 6600.1)


def _encode(name: str, payload: dict, encoding: str) -> bytes:
    if encoding == "json":
        return json.dumps(payload).encode()  # NaN and Infinity as Python writes them
    msg = schemas.message_class(name)()
    for key, value in payload.items():
        if key == "samples":
            msg.samples.extend(value)
        else:
            setattr(msg, key, value)
    return msg.SerializeToString()


def write_log(path: Path, messages: list[tuple[str, dict, int]], encoding: str = "protobuf",
              metadata: dict | None = None) -> Path:
    """``messages``: ``(topic, payload, publisher)`` in file order; publisher 0 or 1."""
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=4096, compression=CompressionType.NONE)
        w.start(profile="", library="fuzz-payloads")
        meta = Machine.paper().to_mapping() if metadata is None else metadata
        w.add_metadata("roller", {str(k): str(v) for k, v in meta.items()})
        ids: dict[tuple[str, int], int] = {}
        for topic, payload, publisher in messages:
            name = EXPECTED_SCHEMA[topic]
            if (topic, publisher) not in ids:
                data, enc = ((schemas.file_descriptor_set_bytes(), "protobuf")
                             if encoding == "protobuf" else
                             (schemas.json_schema_bytes(name), "jsonschema"))
                sid = w.register_schema(name, enc, data)
                ids[topic, publisher] = w.register_channel(topic, encoding, sid)
            t = payload.get("t0_ns", payload.get("t_ns", 0))
            log_time = min(max(int(t), 0), 2**64 - 1)
            w.add_message(ids[topic, publisher], log_time=log_time,
                          data=_encode(name, payload, encoding), publish_time=log_time)
        w.finish()
    return path


def good_blocks(topic: str, n_blocks: int = 6, block: int = 20, rate_hz: float = 1000.0,
                t0_ns: int = T0_NS) -> list[tuple[str, dict, int]]:
    """Plain accelerometer blocks of a tone, for the channels the target does not fuzz."""
    out = []
    for k in range(n_blocks):
        samples = [float((i % 7) - 3) for i in range(k * block, (k + 1) * block)]
        out.append((topic, {"t0_ns": t0_ns + round(k * block * 1e9 / rate_hz),
                            "rate_hz": rate_hz, "samples": samples, "seq": k}, 0))
    return out


def fuzzed_value(fdp) -> float:
    """An odd value from the list, or any double the fuzzer makes."""
    if fdp.ConsumeBool():
        return fdp.PickValueInList(list(ODD_VALUES))
    return fdp.ConsumeFloat()


def fuzzed_time(fdp, t_ns: int, step_ns: int) -> int:
    """The next time: mostly a regular step, sometimes a jump, anywhere in int64."""
    kind = fdp.ConsumeIntInRange(0, 5)
    if kind <= 2:
        t_ns += step_ns
    elif kind == 3:
        t_ns += fdp.ConsumeIntInRange(-4 * 3600 * 10**9, 4 * 3600 * 10**9)
    elif kind == 4:
        t_ns = fdp.ConsumeIntInRange(INT64_MIN, INT64_MAX)
    return min(max(t_ns, INT64_MIN), INT64_MAX)


def start(data: bytes, key: str, lo: float, hi: float):
    """The fuzzer's first choices: ``(provider, encoding, roller record)``, the
    record the paper machine's, with ``key`` declared in ``lo..hi`` or not."""
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    encoding = "json" if fdp.ConsumeBool() else "protobuf"
    meta = Machine.paper().to_mapping()
    if fdp.ConsumeBool():
        meta[key] = repr(fdp.ConsumeFloatInRange(lo, hi))
    return fdp, encoding, meta

"""The batched protobuf fast path inside the MCAP reader, against the generic path.

The reader asks :class:`pipeline.io.mcap.fast_protobuf_factory.FastProtobufDecoderFactory`
first; :func:`generic_reader` swaps in a factory that declines every schema, so
the same ``read`` runs through the ``mcap_protobuf`` decoders alone. The
benchmark times both and checks that the recordings are identical.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator

import numpy as np


class _Declining:
    """A decoder factory that decodes nothing (the generic factories are asked next)."""

    def decoder_for(self, message_encoding, schema):  # noqa: ARG002 - the factory protocol
        return None


@contextlib.contextmanager
def generic_reader() -> Iterator[None]:
    """The MCAP reader without its fast path while inside."""
    from pipeline.io.mcap import collect

    orig = collect.FastProtobufDecoderFactory
    collect.FastProtobufDecoderFactory = _Declining
    try:
        yield
    finally:
        collect.FastProtobufDecoderFactory = orig


def recordings_equal(a, b) -> bool:
    """Same channels (values bit for bit, flags), speed, markers and warnings."""
    if a.channels.keys() != b.channels.keys() or a.t0_ns != b.t0_ns:
        return False
    for name, ca in a.channels.items():
        cb = b.channels[name]
        if (ca.t0_s, ca.rate_hz, ca.sensor) != (cb.t0_s, cb.rate_hz, cb.sensor):
            return False
        if ca.values.tobytes() != cb.values.tobytes() or not np.array_equal(ca.flags, cb.flags):
            return False
    if (a.speed is None) != (b.speed is None):
        return False
    if a.speed is not None and not (np.array_equal(a.speed.t_s, b.speed.t_s)
                                    and a.speed.rpm.tobytes() == b.speed.rpm.tobytes()):
        return False
    return (a.pass_markers == b.pass_markers and [str(w) for w in a.warnings]
            == [str(w) for w in b.warnings] and a.processing == b.processing)


def measure(path: str, repeats: int = 3) -> dict:
    """``read`` of ``path`` with the generic and the fast path: medians and equality."""
    from pipeline.io.mcap.reader import read

    def timed() -> tuple[float, object]:
        t = time.perf_counter()
        rec = read(path)
        return time.perf_counter() - t, rec

    generic_t, fast_t = [], []
    rec_generic = rec_fast = None
    for _ in range(repeats):
        with generic_reader():
            dt, rec_generic = timed()
        generic_t.append(dt)
        dt, rec_fast = timed()
        fast_t.append(dt)
    g, f = float(np.median(generic_t)), float(np.median(fast_t))
    return {"applied": True, "generic_read_s": g, "fast_read_s": f, "speedup": g / f,
            "generic_times_s": generic_t, "fast_times_s": fast_t,
            "identical_recording": recordings_equal(rec_generic, rec_fast)}

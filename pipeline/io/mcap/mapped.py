"""The MCAP reader's side of an input mapping: which topics it takes, their
decoders (ROS 2 CDR through ``mcap-ros2-support``, JSON, protobuf), and the
channels their per-sample messages become.

A mapped topic is decoded with the schema found in the file, whatever its
name; a contract topic of a channel the mapping takes from elsewhere is left
out, so one channel never has two sources.
"""

from __future__ import annotations

from array import array
from collections.abc import Callable
from typing import Any

import numpy as np
from mcap.records import Channel as McapChannel
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from ...recording import ACCEL_TOPICS, AMPLITUDE_TOPIC, PASS_TOPIC, PHASE_TOPIC, SPEED_TOPIC
from ..input_map import AMPLITUDE_NAME, LOG_TIME, PASS_NAME, PHASE_NAME, RPM_NAME, InputMap
from .cdr_fast import FastCdr, Unsupported
from .per_sample import SampleCollector, assemble_samples

#: The contract topic of each channel a mapping may name.
#: Messages of a ROS 2 topic read at once.
BATCH = 8192
CONTRACT_TOPIC = {**{name: topic for topic, name in ACCEL_TOPICS.items()},
                  RPM_NAME: SPEED_TOPIC, PASS_NAME: PASS_TOPIC, PHASE_NAME: PHASE_TOPIC,
                  AMPLITUDE_NAME: AMPLITUDE_TOPIC}


class Mapped:
    """The mapping as the MCAP reader uses it."""

    def __init__(self, input_map: InputMap | None, json_factory) -> None:
        self.map = input_map
        self.by_topic = input_map.by_topic() if input_map is not None else {}
        self.samples = SampleCollector(self.by_topic)
        self.factories = [Ros2DecoderFactory(), json_factory, ProtobufDecoderFactory()]
        #: topic -> contract topic, for the contract's own messages on other topics
        self.renames = ({t: CONTRACT_TOPIC[c] for t, c in input_map.renamed().items()}
                        if input_map is not None else {})
        # only a channel mapped to a topic leaves its contract topic out
        mapped = {c for c, m in input_map.channels.items() if m.topic} if input_map else set()
        self.dropped = ({CONTRACT_TOPIC[c] for c in mapped} - set(self.by_topic)
                        - set(self.renames))
        self._fast: dict[str, FastCdr] = {}
        self._batches: dict[str, tuple[list[bytes], array, Callable]] = {}
        self.bad: dict[str, list] = {}  # topic -> [count, first log time, error]

    def topic_of(self, channel: str, default: str) -> str:
        """The topic a channel is read from."""
        m = self.map.channels.get(channel) if self.map is not None else None
        return m.topic if m is not None and m.topic else default

    def takes(self, topic: str) -> bool:
        return topic in self.by_topic

    def contract_topic(self, topic: str) -> str | None:
        """The contract topic whose messages a topic mapped without a field carries."""
        return self.renames.get(topic)

    def leaves_out(self, topic: str) -> bool:
        """A contract topic whose channel the mapping takes from another topic."""
        return topic in self.dropped

    def decoder(self, ch: McapChannel, schemas: dict[int, Schema], unusable: dict
                ) -> Callable[[bytes], Any] | None:
        """The decoder of a mapped channel, whatever its schema's name; a ROS 2
        topic also gets a batched reader of its numeric fields."""
        decode = find_decoder(ch, schemas, self.factories, unusable)
        schema = schemas.get(ch.schema_id)
        if (decode is not None and schema is not None and schema.encoding == "ros2msg"
                and ch.message_encoding == "cdr" and ch.topic not in self._fast):
            try:
                self._fast[ch.topic] = FastCdr(schema.name, schema.data.decode(),
                                               self.samples.paths(ch.topic))
            except (Unsupported, UnicodeDecodeError):
                pass  # the library's decoder alone
        return decode

    def add(self, topic: str, data: bytes, log_time_ns: int, decode: Callable) -> None:
        """One message of a mapped topic: into the batch of a ROS 2 topic, else decoded."""
        if topic in self._fast:
            batch = self._batches.setdefault(topic, ([], array("q"), decode))
            batch[0].append(data)
            batch[1].append(log_time_ns)
            if len(batch[0]) >= BATCH:
                self._flush(topic)
            return
        self._one(topic, data, log_time_ns, decode)

    def _one(self, topic: str, data: bytes, log_time_ns: int, decode: Callable) -> None:
        try:
            obj = decode(data)
        except Exception as err:  # noqa: BLE001 - a damaged payload: counted, skipped
            entry = self.bad.setdefault(topic, [0, log_time_ns, f"{type(err).__name__}: {err}"])
            entry[0] += 1
            return
        self.samples.add(topic, obj, log_time_ns)

    def _flush(self, topic: str) -> None:
        """A batch read with numpy, checked against the decoder on one message per layout."""
        payloads, log_times, decode = self._batches.pop(topic)
        if not payloads:
            return
        t_log = np.frombuffer(log_times, dtype=np.int64)
        try:
            fast_cdr = self._fast[topic]
            got = fast_cdr.extract(payloads)
            # each layout found is checked on the message it was found from
            ref = SampleCollector(self.by_topic)
            for k in fast_cdr.walked:
                ref.add(topic, decode(payloads[k]), int(t_log[k]))
            at = np.asarray(fast_cdr.walked)
            fast = SampleCollector(self.by_topic)
            fast.add_many(topic, {p: v[at] for p, v in got.items()},
                          {p: v[at] for p, v in got.items() if v.dtype == np.int64}, t_log[at])
            if not all(np.array_equal(a, b, equal_nan=True) for c in ref.series
                       for a, b in zip(ref.arrays(c), fast.arrays(c), strict=True)):
                raise Unsupported("batched reading disagrees with the decoder")
        except Exception:  # noqa: BLE001 - any doubt: the library's decoder, message by message
            del self._fast[topic]
            for data, t in zip(payloads, t_log, strict=True):
                self._one(topic, data, int(t), decode)
            return
        self.samples.add_many(topic, got, {p: v for p, v in got.items() if v.dtype == np.int64},
                              t_log)

    def build(self, col, built: dict, pending: list, topics: dict) -> None:
        """Mapped accelerations into ``built``; speed, pass numbers, phase pulses
        and amplitude settings into ``col``."""
        if self.map is None:
            return
        for topic in list(self._batches):
            self._flush(topic)

        def later(channel: str) -> Callable[[str, int | None], None]:
            return lambda msg, t_ns: pending.append((channel, msg, t_ns))

        self.samples.report(topics, lambda c, msg, t: pending.append((c, msg, t)))
        for topic, (count, t_ns, err) in self.bad.items():
            pending.append((topic, f"{count} undecodable message(s) skipped: {err}", t_ns))
        for name in self.samples.accel_channels():
            t_ns, v = self.samples.arrays(name)
            built[name] = assemble_samples(name, t_ns, v, later(name))
        for name, m in self.map.channels.items():
            if m.topic and m.time == LOG_TIME and name in self.samples.series:
                t_ns, _ = self.samples.arrays(name)
                if t_ns.size:
                    pending.append((name, f"time from the messages' log_time, as the mapping "
                                    f"says ({m.topic} carries no stamp): the logger's clock, "
                                    "which may trail the sample", int(t_ns[0])))
        if RPM_NAME in self.samples.series:
            t_ns, rpm = self.samples.arrays(RPM_NAME)
            col.speed_t_ns.frombytes(t_ns.tobytes())
            col.speed_rpm.frombytes(rpm.tobytes())
        if PASS_NAME in self.samples.series:
            t_ns, p = self.samples.arrays(PASS_NAME)
            col.passes.extend(pass_events(t_ns, p))
        if AMPLITUDE_NAME in self.samples.series:  # each message an entry, checked later
            t_ns, m0r = self.samples.arrays(AMPLITUDE_NAME)
            col.amplitude_t_ns.frombytes(t_ns.tobytes())
            col.amplitude_m0r_kgm.frombytes(m0r.tobytes())
        m = self.map.channels.get(PHASE_NAME)
        if m is not None and m.topic:
            col.phase_seen = True
            if PHASE_NAME in self.samples.series:
                # a message is one pulse, unless its field says 0 (a switch's open state)
                t_ns, v = self.samples.arrays(PHASE_NAME)
                col.phase_t_ns.frombytes(t_ns[np.nan_to_num(v) > 0.5].tobytes())

    def describe(self) -> str:
        assert self.map is not None
        return (f"input mapping from {self.map.source}: "
                + "; ".join(m.describe() for m in self.map.channels.values()))


def find_decoder(ch: McapChannel, schemas: dict[int, Schema], factories: list,
                 unusable: dict, expected: str | None = None) -> Callable[[bytes], Any] | None:
    """The first factory's decoder for a channel, or None with the reason in
    ``unusable[topic]``: its schema missing, not the ``expected`` name, or unusable."""
    schema = schemas.get(ch.schema_id) if ch.schema_id else None
    if ch.schema_id and schema is None:
        unusable[ch.topic] = f"schema id {ch.schema_id} not found in the file"
        return None
    if expected is not None and schema is not None and schema.name != expected:
        unusable[ch.topic] = f"unknown schema {schema.name!r} (expected {expected!r})"
        return None
    for factory in factories:
        try:
            decode = factory.decoder_for(ch.message_encoding, schema)
        except Exception as err:  # noqa: BLE001 - a damaged or unparsable schema text
            name = expected or getattr(schema, "name", None)
            unusable[ch.topic] = f"schema {name!r} unusable: {err}"
            return None
        if decode is not None:
            return decode
    unusable[ch.topic] = (f"no decoder for message encoding {ch.message_encoding!r} "
                          f"(schema encoding {getattr(schema, 'encoding', None)!r})")
    return None


def pass_events(t_ns: np.ndarray, pass_no: np.ndarray) -> list[tuple[int, int, str]]:
    """``(t_ns, pass, event)`` start/end markers from a per-sample pass number
    (0 between passes), at each change, as a CSV ``pass`` column gives them."""
    order = np.argsort(t_ns, kind="stable")
    t, p = t_ns[order], np.nan_to_num(pass_no[order]).astype(np.int64)
    prev = np.concatenate(([0], p[:-1]))
    out = []
    for i in np.flatnonzero(p != prev):
        if prev[i] > 0:
            out.append((int(t[i]), int(prev[i]), "end"))
        if p[i] > 0:
            out.append((int(t[i]), int(p[i]), "start"))
    return out

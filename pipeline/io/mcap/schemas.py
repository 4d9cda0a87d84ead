"""The contract's message schemas: JSON Schema documents and protobuf descriptors.

Both encodings describe the same messages (package ``roller``):
``AccelBlock``, ``SpeedSample`` and ``PassEvent``, contract v2's optional
``PhasePulse`` and v3's optional ``AmplitudeSetting``. The protobuf schema is
a ``FileDescriptorSet`` built in code from ``descriptor_pb2`` (no ``protoc``
step); message classes come from ``message_factory.GetMessageClass``. A log
without the phase pulse or the amplitude setting gets the ``roller.proto``
without that message, so such logs stay the bytes they were before it existed.

Readers never use these classes: they decode with the schema found in the
file. Writers and tests use them.
"""

from __future__ import annotations

import json
from functools import cache

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

PACKAGE = "roller"
ACCEL_BLOCK = "roller.AccelBlock"
SPEED_SAMPLE = "roller.SpeedSample"
PASS_EVENT = "roller.PassEvent"
PHASE_PULSE = "roller.PhasePulse"
AMPLITUDE_SETTING = "roller.AmplitudeSetting"
#: Schemas every contract log registers; PHASE_PULSE only a log with the pulse,
#: AMPLITUDE_SETTING only a log with the amplitude setting.
SCHEMA_NAMES = (ACCEL_BLOCK, SPEED_SAMPLE, PASS_EVENT)
PROTO_FILE_NAME = "roller.proto"

_F = descriptor_pb2.FieldDescriptorProto

# (name, number, type, label) per message, as the contract's field table.
_FIELDS: dict[str, tuple[tuple[str, int, int, int], ...]] = {
    "AccelBlock": (
        ("t0_ns", 1, _F.TYPE_INT64, _F.LABEL_OPTIONAL),
        ("rate_hz", 2, _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL),
        ("samples", 3, _F.TYPE_FLOAT, _F.LABEL_REPEATED),
        ("seq", 4, _F.TYPE_UINT64, _F.LABEL_OPTIONAL),
        ("sensor", 5, _F.TYPE_STRING, _F.LABEL_OPTIONAL),
    ),
    "SpeedSample": (
        ("t_ns", 1, _F.TYPE_INT64, _F.LABEL_OPTIONAL),
        ("rpm", 2, _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL),
    ),
    "PassEvent": (
        ("t_ns", 1, _F.TYPE_INT64, _F.LABEL_OPTIONAL),
        ("pass", 2, _F.TYPE_INT32, _F.LABEL_OPTIONAL),
        ("event", 3, _F.TYPE_STRING, _F.LABEL_OPTIONAL),
    ),
    "PhasePulse": (
        ("t_ns", 1, _F.TYPE_INT64, _F.LABEL_OPTIONAL),
    ),
    "AmplitudeSetting": (
        ("t_ns", 1, _F.TYPE_INT64, _F.LABEL_OPTIONAL),
        ("m0r_kgm", 2, _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL),
    ),
}
#: The optional messages, left out of the ``roller.proto`` of a log without them.
_OPTIONAL_MESSAGES = {"PhasePulse": "phase_pulse", "AmplitudeSetting": "amplitude"}

JSON_SCHEMAS: dict[str, dict] = {
    ACCEL_BLOCK: {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": ACCEL_BLOCK,
        "description": "A block of accelerometer samples, m/s^2, up positive.",
        "type": "object",
        "properties": {
            "t0_ns": {"type": "integer",
                      "description": "time of the block's first sample, ns since the UNIX epoch"},
            "rate_hz": {"type": "number", "description": "sample rate, Hz"},
            "samples": {"type": "array", "items": {"type": ["number", "null"]},
                        "description": "m/s^2; null marks an invalid sample"},
            "seq": {"type": "integer", "minimum": 0,
                    "description": "block counter per channel; a gap means dropped blocks"},
            "sensor": {"type": "string", "description": "sensor name, optional"},
        },
        "required": ["t0_ns", "rate_hz", "samples", "seq"],
    },
    SPEED_SAMPLE: {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": SPEED_SAMPLE,
        "description": "One vibrator speed pickup sample.",
        "type": "object",
        "properties": {
            "t_ns": {"type": "integer", "description": "ns since the UNIX epoch"},
            "rpm": {"type": ["number", "null"], "description": "eccentric shaft speed, rpm"},
        },
        "required": ["t_ns", "rpm"],
    },
    PASS_EVENT: {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": PASS_EVENT,
        "description": "A pass start or end marker.",
        "type": "object",
        "properties": {
            "t_ns": {"type": "integer", "description": "ns since the UNIX epoch"},
            "pass": {"type": "integer", "minimum": 1, "description": "1-based pass number"},
            "event": {"type": "string", "enum": ["start", "end"]},
        },
        "required": ["t_ns", "pass", "event"],
    },
    PHASE_PULSE: {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": PHASE_PULSE,
        "description": "The eccentric passing its reference angle phase_ref_rad.",
        "type": "object",
        "properties": {
            "t_ns": {"type": "integer", "description": "ns since the UNIX epoch"},
        },
        "required": ["t_ns"],
    },
    AMPLITUDE_SETTING: {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": AMPLITUDE_SETTING,
        "description": "The amplitude setting in force from t_ns on.",
        "type": "object",
        "properties": {
            "t_ns": {"type": "integer",
                     "description": "from when it holds, ns since the UNIX epoch"},
            "m0r_kgm": {"type": "number",
                        "description": "eccentric moment m0*r of the setting, kg m"},
        },
        "required": ["t_ns", "m0r_kgm"],
    },
}


def json_schema_bytes(name: str) -> bytes:
    """Schema data of a ``jsonschema`` MCAP schema record (UTF-8 JSON)."""
    return json.dumps(JSON_SCHEMAS[name], sort_keys=True, separators=(",", ":")).encode()


@cache
def file_descriptor_proto(phase_pulse: bool = True,
                          amplitude: bool = True) -> descriptor_pb2.FileDescriptorProto:
    """The ``roller.proto`` file descriptor (proto3, ``samples`` packed); without
    ``PhasePulse`` when ``phase_pulse`` is false, without ``AmplitudeSetting``
    when ``amplitude`` is false."""
    fdp = descriptor_pb2.FileDescriptorProto(name=PROTO_FILE_NAME, package=PACKAGE,
                                             syntax="proto3")
    wanted = {"phase_pulse": phase_pulse, "amplitude": amplitude}
    for msg_name, msg_fields in _FIELDS.items():
        if not wanted.get(_OPTIONAL_MESSAGES.get(msg_name, ""), True):
            continue
        msg = fdp.message_type.add(name=msg_name)
        for name, number, ftype, label in msg_fields:
            f = msg.field.add(name=name, number=number, type=ftype, label=label,
                              json_name=name)
            if label == _F.LABEL_REPEATED:
                f.options.packed = True
    return fdp


@cache
def file_descriptor_set_bytes(phase_pulse: bool = False, amplitude: bool = False) -> bytes:
    """Schema data of a ``protobuf`` MCAP schema record: a serialized
    ``FileDescriptorSet``, with ``PhasePulse`` and ``AmplitudeSetting`` for a
    log that carries them."""
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.append(file_descriptor_proto(phase_pulse, amplitude))
    return fds.SerializeToString(deterministic=True)


@cache
def _pool() -> descriptor_pool.DescriptorPool:
    pool = descriptor_pool.DescriptorPool()
    pool.Add(file_descriptor_proto())
    return pool


@cache
def message_class(name: str) -> type:
    """Protobuf message class for a full schema name, e.g. ``roller.AccelBlock``."""
    return message_factory.GetMessageClass(_pool().FindMessageTypeByName(name))

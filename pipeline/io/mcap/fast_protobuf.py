"""A fast, batched decoder for the contract's ``roller.AccelBlock``, ``roller.SpeedSample``,
``roller.PhasePulse`` and ``roller.AmplitudeSetting``.

The generic path decodes one message at a time (``mcap_protobuf``'s decoder,
then the fields read one by one into the collector); for a log of hours that
per-message work is most of the reading time. These messages are small and
flat, and a logger writes them all alike, so they are decoded here in batches
straight from the wire format: the first payload of a batch is parsed field by
field (tags, varints, the 64-bit ``double``, the packed ``float`` field) into a
*layout* (where each field sits); every payload of the same length whose tag
bytes, varint ends and length prefixes sit at the same places parses the same
way, so all of them are read at once with numpy (varints by 7-bit groups, the
``double`` and the samples as ``<f8``/``<f4`` views). Payloads that match no
layout get layouts of their own.

Used only when the file's schema is exactly the contract's (the message
defined once, proto3, with the contract's field names, numbers, types and
labels and nothing else) and the generic factory accepts the schema too; for
anything else the factory (:mod:`.fast_protobuf_factory`) returns None and the
generic factory decides. A batch holding any payload this reader is not
sure of (a contract field with another wire type, groups, a malformed varint or
length, invalid UTF-8, too many layouts) goes to the generic decoder whole, so
errors and edge cases behave exactly as there. What it accepts, it accepts as
protobuf parsers do: fields in any order, the last value of a repeated scalar
field wins, ``samples`` packed, non-packed or both (concatenated), unknown
fields skipped, absent fields at their proto3 defaults.

Results equal the generic path's: the same int64/uint64/float64 values, and
float32 samples with NaN made quiet exactly as the generic path's conversion
through a Python float does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .schemas import ACCEL_BLOCK, AMPLITUDE_SETTING, PHASE_PULSE, SPEED_SAMPLE

_MAX_FIELD = (1 << 29) - 1  # largest valid field number
#: Layouts tried per batch before the batch is left to the generic decoder.
MAX_LAYOUTS = 64
#: Payloads per topic decoded together (bounds the payloads held at once).
BATCH = 4096

# Field kinds: how a contract field's value is read.
_INT64, _UINT64, _DOUBLE, _FLOATS, _STRING = "int64", "uint64", "double", "floats", "string"
_WIRE = {_INT64: 0, _UINT64: 0, _DOUBLE: 1, _FLOATS: 2, _STRING: 2}
#: Per message: field number -> (name, kind).
SPECS: dict[str, dict[int, tuple[str, str]]] = {
    ACCEL_BLOCK: {1: ("t0_ns", _INT64), 2: ("rate_hz", _DOUBLE), 3: ("samples", _FLOATS),
                  4: ("seq", _UINT64), 5: ("sensor", _STRING)},
    SPEED_SAMPLE: {1: ("t_ns", _INT64), 2: ("rpm", _DOUBLE)},
    PHASE_PULSE: {1: ("t_ns", _INT64)},
    AMPLITUDE_SETTING: {1: ("t_ns", _INT64), 2: ("m0r_kgm", _DOUBLE)},
}


class NeedsGeneric(Exception):
    """A payload this reader is not sure of: the generic decoder must read it."""


def _varint(data: bytes, pos: int) -> tuple[int, int]:
    """Unsigned varint at ``pos``: (value, next position); at most 64 bits."""
    result = 0
    shift = 0
    n = len(data)
    while True:
        if pos >= n:
            raise NeedsGeneric
        b = data[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if b < 0x80:
            if shift == 63 and b > 1:
                raise NeedsGeneric  # more than 64 bits
            return result, pos
        shift += 7
        if shift > 63:
            raise NeedsGeneric


@dataclass(frozen=True)
class _Entry:
    """One field occurrence in a payload: bytes [tag, value) and [value, end)."""

    field: int
    kind: str  # a field kind, "float1" (one non-packed sample) or "" (unknown field)
    wire: int
    tag: int
    value: int  # start of the varint / fixed value / length prefix
    content: int  # start of a length-delimited field's content (else == value)
    end: int


def layout(data: bytes, spec: dict[int, tuple[str, str]]) -> list[_Entry]:
    """Where each field of one payload sits.

    Raises
    ------
    NeedsGeneric
        Anything outside the plain cases (see the module notes).
    """
    out = []
    pos, n = 0, len(data)
    while pos < n:
        tag_at = pos
        tag, pos = _varint(data, pos)
        field, wire = tag >> 3, tag & 7
        if field == 0 or field > _MAX_FIELD:
            raise NeedsGeneric
        known = spec.get(field)
        kind = ""
        if known is not None:
            kind = known[1]
            if kind == _FLOATS and wire == 5:
                kind = "float1"
            elif wire != _WIRE[kind]:
                raise NeedsGeneric  # a contract field with another wire type
        value = content = pos
        if wire == 0:
            _, pos = _varint(data, pos)
            content = value
        elif wire == 1:
            pos += 8
        elif wire == 5:
            pos += 4
        elif wire == 2:
            size, content = _varint(data, pos)
            pos = content + size
            if kind == _FLOATS and size % 4:
                raise NeedsGeneric
        else:
            raise NeedsGeneric  # groups and invalid wire types
        if pos > n:
            raise NeedsGeneric
        if kind == _STRING:
            try:
                data[content:pos].decode("utf-8")
            except UnicodeDecodeError:
                raise NeedsGeneric from None
        out.append(_Entry(field, kind, wire, tag_at, value, content, pos))
    return out


def _matching(m: np.ndarray, data: bytes, entries: list[_Entry]) -> np.ndarray:
    """Rows of ``m`` (payloads of the template's length) that parse as ``entries``."""
    tpl = np.frombuffer(data, dtype=np.uint8)
    ok = np.ones(m.shape[0], dtype=bool)
    for e in entries:
        # same tag bytes
        ok &= (m[:, e.tag:e.value] == tpl[e.tag:e.value]).all(axis=1)
        if e.wire == 0:
            # same varint length: continuation bits on all but the last byte
            if e.end - e.value > 1:
                ok &= (m[:, e.value:e.end - 1] >= 0x80).all(axis=1)
            ok &= m[:, e.end - 1] < 0x80
            if e.end - e.value == 10:
                ok &= m[:, e.end - 1] <= 1
        elif e.wire == 2:
            # same length prefix; a string must be the template's (checked UTF-8)
            stop = e.end if e.kind == _STRING else e.content
            ok &= (m[:, e.value:stop] == tpl[e.value:stop]).all(axis=1)
    return ok


def _varints(m: np.ndarray, start: int, end: int) -> np.ndarray:
    v = np.zeros(m.shape[0], dtype=np.uint64)
    for i in range(end - start):
        v |= (m[:, start + i] & 0x7F).astype(np.uint64) << np.uint64(7 * i)
    return v


def _fixed(m: np.ndarray, start: int, size: int, dtype: str) -> np.ndarray:
    return np.ascontiguousarray(m[:, start:start + size]).view(dtype)


@dataclass
class Batch:
    """Decoded fields of a batch of payloads, one row per payload, in order.

    ``fields`` holds one array per scalar field (proto3 defaults where absent);
    ``samples`` the float32 samples of all rows, row ``i`` at
    ``samples[offsets[i]:offsets[i] + sizes[i]]``; ``strings`` each row's
    string field (None when the message has none).
    """

    fields: dict[str, np.ndarray]
    samples: np.ndarray
    sizes: np.ndarray
    offsets: np.ndarray
    strings: list[str] | None


#: One layout group of a batch: the payloads' rows, their bytes as a
#: (rows, length) matrix, and the layout they share.
_Group = tuple[np.ndarray, np.ndarray, list[_Entry]]


def decode_batch(payloads: list[bytes], name: str) -> Batch:
    """Decode payloads of message ``name`` (a key of :data:`SPECS`).

    Raises
    ------
    NeedsGeneric
        Some payload needs the generic decoder (the whole batch should go there).
    """
    spec = SPECS[name]
    n = len(payloads)
    scalars = {fname: np.zeros(n, dtype={_INT64: np.int64, _UINT64: np.uint64,
                                         _DOUBLE: np.float64}[kind])
               for fname, kind in spec.values() if kind in (_INT64, _UINT64, _DOUBLE)}
    has_samples = any(kind == _FLOATS for _, kind in spec.values())
    has_string = any(kind == _STRING for _, kind in spec.values())
    sizes = np.zeros(n, dtype=np.int64)
    strings: list[str] | None = [""] * n if has_string else None
    groups = _layout_groups(payloads, spec)
    _scalars_and_sizes(groups, spec, scalars, strings, sizes)
    offsets = np.zeros(n, dtype=np.int64)
    if n > 1:
        np.cumsum(sizes[:-1], out=offsets[1:])
    samples = _samples(groups, offsets, int(sizes.sum()) if has_samples else 0)
    return Batch(scalars, samples, sizes, offsets, strings)


def _layout_groups(payloads: list[bytes], spec: dict[int, tuple[str, str]]) -> list[_Group]:
    """The payloads grouped by length, then by layout (empty payloads in none).

    Raises
    ------
    NeedsGeneric
        More than :data:`MAX_LAYOUTS` layouts.
    """
    groups: list[_Group] = []
    lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
    uniq, inverse = np.unique(lengths, return_inverse=True)
    n_layouts = 0
    for g, length in enumerate(uniq):
        rows = np.flatnonzero(inverse == g)
        if length == 0:
            continue  # an empty payload: every field at its default
        m = np.frombuffer(b"".join([payloads[i] for i in rows]), dtype=np.uint8)
        m = m.reshape(rows.size, int(length))
        left = np.arange(rows.size)
        while left.size:
            n_layouts += 1
            if n_layouts > MAX_LAYOUTS:
                raise NeedsGeneric
            tpl = payloads[rows[left[0]]]
            entries = layout(tpl, spec)
            sub = m[left]
            ok = _matching(sub, tpl, entries)
            ok[0] = True
            groups.append((rows[left[ok]], sub[ok], entries))
            left = left[~ok]
    return groups


def _scalars_and_sizes(groups: list[_Group], spec: dict[int, tuple[str, str]],
                       scalars: dict[str, np.ndarray], strings: list[str] | None,
                       sizes: np.ndarray) -> None:
    """Fill ``scalars`` and ``strings`` (the last occurrence wins) and add each
    payload's sample count to ``sizes``."""
    for rows, m, entries in groups:
        for e in entries:
            fname, kind = spec.get(e.field, ("", e.kind))
            if kind in (_INT64, _UINT64):
                v = _varints(m, e.value, e.end)
                scalars[fname][rows] = v.view(np.int64) if kind == _INT64 else v
            elif kind == _DOUBLE:
                scalars[fname][rows] = _fixed(m, e.value, 8, "<f8")[:, 0]
            elif kind == _STRING:
                text = bytes(m[0, e.content:e.end]).decode("utf-8")
                for r in rows:
                    strings[r] = text  # type: ignore[index]
            elif e.kind == _FLOATS:
                sizes[rows] += (e.end - e.content) // 4
            elif e.kind == "float1":
                sizes[rows] += 1


def _samples(groups: list[_Group], offsets: np.ndarray, total: int) -> np.ndarray:
    """Every payload's samples (float32), payload ``i``'s from ``offsets[i]``."""
    samples = np.empty(total, dtype="<f4")
    for rows, m, entries in groups:
        at = offsets[rows].copy()
        for e in entries:
            if e.kind == _FLOATS:
                k = (e.end - e.content) // 4
                if k:
                    vals = _fixed(m, e.content, 4 * k, "<f4")
                    samples[at[:, None] + np.arange(k)] = vals
                    at += k
            elif e.kind == "float1":
                samples[at] = _fixed(m, e.value, 4, "<f4")[:, 0]
                at += 1
    nan = np.isnan(samples)
    if nan.any():
        # the generic path reads each sample through a double: a signalling NaN
        # comes back quiet; the same conversion here keeps the bits equal
        with np.errstate(invalid="ignore"):  # a signalling NaN "fails" the cast by design
            samples[nan] = samples[nan].astype(np.float64).astype(np.float32)
    return samples


def decode_one(data: bytes, name: str) -> dict[str, Any]:
    """One payload as a dict of every field (``samples`` a float32 array)."""
    b = decode_batch([data], name)
    out: dict[str, Any] = {}
    for fname, kind in SPECS[name].values():
        if kind == _FLOATS:
            out[fname] = b.samples
        elif kind == _STRING:
            out[fname] = b.strings[0]  # type: ignore[index]
        elif kind == _DOUBLE:
            out[fname] = float(b.fields[fname][0])
        else:
            out[fname] = int(b.fields[fname][0])
    return out


__all__ = ["BATCH", "SPECS", "Batch", "NeedsGeneric", "decode_batch", "decode_one", "layout"]

"""Batched extraction of numeric fields from ROS 2 CDR messages, with numpy.

An hour of one IMU at 1 kHz is 3.6 million ``sensor_msgs/msg/Imu`` messages;
decoding each through ``mcap-ros2-support`` costs tens of microseconds. Here
the byte offset of each wanted field is found once per message length by
walking the message definition (from the schema in the file) over one
payload, and the field is then read from every payload of that length at
once. Messages of one length share their layout only if their strings and
sequences have the same lengths, so those length fields are checked for every
message (another run of lengths gets its own walk); and the caller compares one message per batch against the library's
decoder, falling back to it on any difference. Only scalar primitive fields
outside arrays are read this way.
"""

from __future__ import annotations

import re

import numpy as np

#: CDR size (and alignment) of each primitive, and its numpy type.
PRIMITIVES = {"bool": (1, "u1"), "byte": (1, "u1"), "char": (1, "u1"), "int8": (1, "i1"),
              "uint8": (1, "u1"), "int16": (2, "i2"), "uint16": (2, "u2"),
              "int32": (4, "i4"), "uint32": (4, "u4"), "int64": (8, "i8"),
              "uint64": (8, "u8"), "float32": (4, "f4"), "float64": (8, "f8")}
_ARRAY = re.compile(r"^(.*?)\[(<=)?(\d*)\]$")
#: Fields of a ROS 2 time stamp, read as a ``{sec, nanosec}`` pair.
STAMP_FIELDS = ("sec", "nanosec")


class Unsupported(Exception):
    """The message definition or payload is outside what the batch reader handles."""


def _short(name: str, package: str) -> str:
    parts = name.split("/")
    if len(parts) == 1:
        return "std_msgs/Header" if name == "Header" else f"{package}/{name}"
    return f"{parts[0]}/{parts[-1]}"


def parse_msgdefs(schema_name: str, text: str) -> tuple[str, dict[str, list[tuple]]]:
    """The root name and each message's fields ``(type, kind, length, name)``,
    ``kind`` one of ``scalar``, ``fixed`` or ``sequence``; types as ``pkg/Name``."""
    sections = re.split(r"^=+\s*$", text, flags=re.MULTILINE)
    defs: dict[str, list[tuple]] = {}
    root = _short(schema_name, "")
    for i, sec in enumerate(sections):
        lines = sec.strip().splitlines()
        name = root
        if i:
            if not lines or not lines[0].startswith("MSG:"):
                raise Unsupported("a section without a MSG: line")
            name = _short(lines[0][4:].strip(), "")
            lines = lines[1:]
        package = name.split("/")[0]
        fields = []
        for line in lines:
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            tokens = line.split()
            if len(tokens) < 2 or "=" in tokens[1] or (len(tokens) > 2 and tokens[2] == "="):
                continue  # a constant, not a field
            typ, kind, n = tokens[0], "scalar", 0
            m = _ARRAY.match(typ)
            if m:
                typ, bounded, digits = m.groups()
                kind, n = ("fixed", int(digits)) if digits and not bounded else ("sequence", 0)
            typ = typ.split("<=")[0]  # bounded strings
            if typ not in PRIMITIVES and typ not in ("string", "wstring"):
                typ = _short(typ, package)
            fields.append((typ, kind, n, tokens[1]))
        defs[name] = fields
    return root, defs


class _Walk:
    """One payload walked field by field, as the CDR reader would."""

    def __init__(self, defs: dict, data: bytes, wanted: set[str]) -> None:
        if len(data) < 4 or data[1] not in (0, 1):
            raise Unsupported("not plain CDR")
        self.defs, self.data, self.wanted = defs, data, wanted
        self.endian = "<" if data[1] == 1 else ">"
        self.pos = 4
        self.found: dict[str, tuple[int, str]] = {}
        self.lengths: list[int] = []  # offsets of the string and sequence lengths read

    def _align(self, size: int) -> None:
        self.pos += (-(self.pos - 4)) % size

    def _count(self) -> int:
        self._align(4)
        if self.pos + 4 > len(self.data):
            raise Unsupported("payload shorter than its definition")
        self.lengths.append(self.pos)
        n = int(np.frombuffer(self.data, self.endian + "u4", 1, self.pos)[0])
        self.pos += 4
        return n

    def message(self, name: str, prefix: str) -> None:
        if name not in self.defs:
            raise Unsupported(f"no definition of {name}")
        for typ, kind, n, fname in self.defs[name]:
            path = prefix + fname
            count = 1 if kind == "scalar" else n if kind == "fixed" else self._count()
            if typ in PRIMITIVES:
                size, dtype = PRIMITIVES[typ]
                if count:
                    self._align(size)
                if kind == "scalar" and path in self.wanted:
                    self.found[path] = (self.pos, dtype)
                self.pos += size * count
            elif typ == "string":
                for _ in range(count):
                    n = self._count()  # moves pos past the length first
                    self.pos += n
            elif typ == "wstring":
                raise Unsupported("wstring")
            else:
                for _ in range(count):
                    self.message(typ, path + "." if kind == "scalar" else "\0")
            if self.pos > len(self.data):
                raise Unsupported("payload shorter than its definition")


class FastCdr:
    """Numeric fields of one ROS 2 message type, read in batches.

    Parameters
    ----------
    schema_name, schema_text : str
        The ``ros2msg`` schema from the file.
    paths : list of str
        Dotted paths of scalar primitive fields, or of a stamp (its ``sec``
        and ``nanosec`` are read).
    """

    def __init__(self, schema_name: str, schema_text: str, paths: list[str]) -> None:
        self.root, self.defs = parse_msgdefs(schema_name, schema_text)
        self.paths = list(paths)
        self.wanted = set(paths) | {f"{p}.{f}" for p in paths for f in STAMP_FIELDS}

    def _layout(self, data: bytes):
        """``(found, length offsets, endian)`` of one payload's layout, or None."""
        try:
            w = _Walk(self.defs, data, self.wanted)
            w.message(self.root, "")
        except (Unsupported, ValueError, IndexError):
            return None
        return w.found, w.lengths, w.endian

    def extract(self, payloads: list[bytes]) -> dict[str, np.ndarray]:
        """Per path its values (float64; a stamp as int64 epoch ns), in payload order.

        Raises
        ------
        Unsupported
            A path is not a scalar primitive or stamp outside arrays, or a
            payload does not fit the message definition.
        """
        sizes = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
        out = {p: np.empty(len(payloads), dtype=np.float64) for p in self.paths}
        stamps: dict[str, np.ndarray] = {}
        self.walked = []  # the payload that set each layout used, for the caller to check
        for size in np.unique(sizes):
            idx = np.flatnonzero(sizes == size)
            rows = np.frombuffer(b"".join(payloads[i] for i in idx), np.uint8).reshape(
                idx.size, int(size))
            left = np.ones(idx.size, dtype=bool)
            while left.any():
                # one layout per run of equal string and sequence lengths
                first = int(np.argmax(left))
                self.walked.append(int(idx[first]))
                layout = self._layout(payloads[idx[first]])
                if layout is None:
                    raise Unsupported("a payload that does not fit its definition")
                found, lengths, endian = layout
                same = left.copy()
                for off in lengths:
                    same &= np.all(rows[:, off:off + 4] == rows[first, off:off + 4], axis=1)
                for p in self.paths:
                    out[p][idx[same]], stamp = self._read(rows[same], found, p, endian)
                    if stamp is not None:
                        stamps.setdefault(p, np.zeros(len(payloads), np.int64))[idx[same]] = stamp
                left &= ~same
        return {**out, **stamps}

    def _read(self, rows: np.ndarray, found: dict, path: str, endian: str):
        def col(p: str) -> np.ndarray:
            off, dtype = found[p]
            size = PRIMITIVES_BY_DTYPE[dtype]
            return np.ascontiguousarray(rows[:, off:off + size]).view(endian + dtype).ravel()

        if path in found:
            return col(path).astype(np.float64), None
        sec, nsec = (f"{path}.{f}" for f in STAMP_FIELDS)
        if sec in found and nsec in found:
            t = col(sec).astype(np.int64) * 1_000_000_000 + col(nsec).astype(np.int64)
            return t.astype(np.float64), t
        raise Unsupported(f"{path} is not a scalar number or stamp outside arrays")


PRIMITIVES_BY_DTYPE = {dtype: size for size, dtype in PRIMITIVES.values()}

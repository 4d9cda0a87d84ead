"""Replay an MCAP log as a logger writes it: paced, in small chunks, rotated.

For trying ``live`` beside no roller, for its tests and its benchmark:
``python -m pipeline.live.replay LOG.mcap FOLDER --speed 10 --rotate-s 60``
writes ``FOLDER/<stem>_000.mcap``, ``_001``, ... at ten times the log's own
pace, a new file every 60 s of log time, each chunk of 64 KiB (zstd) reaching
the file as it closes, as the ``mcap`` writer of a logger delivers them. The
messages are copied as they are (schemas, channels, the ``roller`` record).

:class:`Replay` notes when each chunk reached the file (``flushes``: the
monotonic time, the file, and the latest log time in it), from which a test
reads how long a pass's end took to reach the tables.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

#: The chunk a live logger should write (bytes): see the contract on live.
CHUNK_BYTES = 64 * 1024


@dataclass
class Replay:
    """A paced copy of ``source`` into ``folder``.

    Parameters
    ----------
    source : path-like
        An MCAP log with a summary (read with the seeking reader).
    folder : path-like
        Where the files go (made if missing).
    speed : float
        Log seconds per wall second.
    rotate_s : float or None
        Log seconds per file; None writes one file.
    chunk_bytes : int
        The writer's chunk size (bytes).
    name : str or None
        The single file's name (``rotate_s`` None); default the source's.
    repeat : int
        Times the log is played, each after the last (its times shifted by
        the log's span and a second): a long log from a short one. JSON
        messages only (their payload times are shifted too).
    """

    source: str | os.PathLike
    folder: str | os.PathLike
    speed: float = 10.0
    rotate_s: float | None = None
    chunk_bytes: int = CHUNK_BYTES
    name: str | None = None
    repeat: int = 1
    flushes: list[tuple[float, str, int]] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    stop: threading.Event = field(default_factory=threading.Event)

    def _open(self, k: int, schemas, channels, metadata):
        stem = Path(self.source).stem
        name = (self.name or Path(self.source).name) if self.rotate_s is None \
            else f"{stem}_{k:03d}.mcap"
        path = Path(self.folder) / name
        fh = open(path, "wb")  # noqa: SIM115 - closed by _close
        w = Writer(fh, chunk_size=self.chunk_bytes, compression=CompressionType.ZSTD)
        w.start(profile="", library="pipeline.live.replay")
        ids = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in schemas.items()}
        chans = {cid: w.register_channel(c.topic, c.message_encoding, ids.get(c.schema_id, 0),
                                         dict(c.metadata)) for cid, c in channels.items()}
        for m in metadata:
            w.add_metadata(m.name, dict(m.metadata))
        fh.flush()
        self.files.append(str(path))
        return fh, w, chans

    def _flushed(self, fh, last_log_ns: int, written: int) -> int:
        """Flush what the writer handed the file; note it when it grew."""
        pos = fh.tell()
        if pos != written:
            fh.flush()
            self.flushes.append((time.monotonic(), self.files[-1], last_log_ns))
        return pos

    def run(self) -> None:
        """Write the whole log at ``speed`` (returns early when :attr:`stop` is set)."""
        Path(self.folder).mkdir(parents=True, exist_ok=True)
        with open(self.source, "rb") as src:
            reader = make_reader(src)
            summary = reader.get_summary()
            schemas = dict(summary.schemas) if summary else {}
            channels = dict(summary.channels) if summary else {}
            metadata = list(reader.iter_metadata())
            k, t_first, file_t0 = 0, None, None
            fh, w, chans = self._open(k, schemas, channels, metadata)
            written, wall0 = fh.tell(), time.monotonic()
            for channel, msg in _played(reader, self.repeat):
                if self.stop.is_set():
                    break
                t_first = msg.log_time if t_first is None else t_first
                file_t0 = msg.log_time if file_t0 is None else file_t0
                lag = (msg.log_time - t_first) / 1e9 / self.speed - (time.monotonic() - wall0)
                if lag > 0:
                    time.sleep(lag)
                if self.rotate_s is not None and (msg.log_time - file_t0) / 1e9 >= self.rotate_s:
                    w.finish()
                    self._flushed(fh, msg.log_time, written)
                    fh.close()
                    k, file_t0 = k + 1, msg.log_time
                    fh, w, chans = self._open(k, schemas, channels, metadata)
                    written = fh.tell()
                w.add_message(chans[channel.id], msg.log_time, msg.data, msg.publish_time,
                              msg.sequence)
                written = self._flushed(fh, msg.log_time, written)
            w.finish()
            self._flushed(fh, 2**63 - 1, written)
            fh.close()

    def start(self) -> threading.Thread:
        """Run in a thread (started); join it, or set :attr:`stop`."""
        th = threading.Thread(target=self.run, name="replay", daemon=True)
        th.start()
        return th


def _shifted(data: bytes, shift_ns: int) -> bytes:
    """A JSON payload with its times (``t0_ns``, ``t_ns``) moved by ``shift_ns``."""
    obj = json.loads(data)
    for key in ("t0_ns", "t_ns"):
        if key in obj:
            obj[key] = int(obj[key]) + shift_ns
    return json.dumps(obj, separators=(",", ":")).encode()


def _played(reader, repeat: int):
    """``(channel, message)`` of the log, ``repeat`` times one after the other."""
    stats = reader.get_summary().statistics if repeat > 1 else None
    span_ns = 0 if stats is None else stats.message_end_time - stats.message_start_time + 10**9
    for k in range(repeat):
        for _schema, channel, msg in reader.iter_messages(log_time_order=True):
            if k == 0:
                yield channel, msg
                continue
            if channel.message_encoding != "json":
                raise ValueError("repeat needs a log of JSON messages")
            shift = k * span_ns
            yield channel, dataclasses.replace(msg, log_time=msg.log_time + shift,
                                               publish_time=msg.publish_time + shift,
                                               data=_shifted(msg.data, shift))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m pipeline.live.replay",
                                description="replay an MCAP log as a logger writes it")
    p.add_argument("source", help="an MCAP log with a summary")
    p.add_argument("folder", help="where to write the files")
    p.add_argument("--speed", type=float, default=1.0, help="log seconds per second (1)")
    p.add_argument("--rotate-s", type=float, default=None, help="log seconds per file")
    p.add_argument("--repeat", type=int, default=1, help="play the log N times (JSON logs)")
    p.add_argument("--chunk-bytes", type=int, default=CHUNK_BYTES, help="chunk size (bytes)")
    a = p.parse_args(argv)
    Replay(a.source, a.folder, a.speed, a.rotate_s, a.chunk_bytes, repeat=a.repeat).run()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

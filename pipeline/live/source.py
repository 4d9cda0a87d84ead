"""Tailing a live source: a log file still being written, or a logger's folder.

A :class:`LogSource` lists the log files of ``SOURCE`` (the file itself, or
the ``*.mcap`` and ``*.csv`` files of a folder, in name order, as a logger
that rotates its files numbers them) and watches them grow. There is no
inotify in the standard library, so :meth:`LogSource.wait` is a bounded
poll: it looks at each file's size and modification time every
``poll_s`` seconds (0.25 s by default) and returns as soon as one changed,
or when the timeout passes; between looks the process sleeps.

What has been flushed is read as it is: the MCAP reader keeps every complete
message before a cut, so a record still being written at the end of the
file only waits for the next look. A CSV export is read up to its last
complete line (:func:`csv_snapshot`), for the same reason. Standard library
only.
"""

from __future__ import annotations

import os
import shutil
import threading
import time
from dataclasses import dataclass
from pathlib import Path

#: Log suffixes a folder is searched for (the contract's two formats).
LOG_SUFFIXES = (".mcap", ".csv")
#: Seconds between two looks at the files' sizes.
POLL_S = 0.25
#: Bytes copied at a time when a CSV export is cut at its last line.
COPY_BLOCK = 1 << 20


@dataclass(frozen=True)
class FileState:
    """What one look saw of a log file: its size (bytes) and mtime (ns)."""

    path: str
    size: int
    mtime_ns: int


def _is_log(p: Path) -> bool:
    # a hidden or temporary file (a logger's own ".name.tmp") is not yet a log
    return (p.suffix.lower() in LOG_SUFFIXES and not p.name.startswith(".")
            and p.is_file())


class LogSource:
    """The log files of ``SOURCE`` and their growth.

    Parameters
    ----------
    source : path-like
        A log file (it may not exist yet: the logger has not opened it) or a
        folder a logger writes its files into.
    poll_s : float
        Seconds between two looks (bounded poll).
    """

    def __init__(self, source: str | os.PathLike, poll_s: float = POLL_S) -> None:
        self.source = Path(source)
        self.poll_s = float(poll_s)
        self.seen: dict[str, FileState] = {}
        self.last_growth = time.monotonic()

    @property
    def is_folder(self) -> bool:
        return self.source.is_dir()

    def files(self) -> list[str]:
        """The log files now in ``SOURCE``, in the order the logger wrote them."""
        if self.source.is_dir():
            return sorted(str(p) for p in self.source.iterdir() if _is_log(p))
        return [str(self.source)] if self.source.is_file() else []

    def look(self) -> list[str]:
        """One look: the files that are new or changed since the last one."""
        changed = []
        for path in self.files():
            try:
                st = os.stat(path)
            except OSError:
                continue  # rotated away between the listing and the look
            now = FileState(path, st.st_size, st.st_mtime_ns)
            if self.seen.get(path) != now:
                self.seen[path] = now
                changed.append(path)
        if changed:
            self.last_growth = time.monotonic()
        return changed

    def idle_s(self) -> float:
        """Seconds since a file last grew (or appeared)."""
        return time.monotonic() - self.last_growth

    def wait(self, timeout_s: float, stop: threading.Event | None = None) -> list[str]:
        """Look every ``poll_s`` until a file changes, ``timeout_s`` passes or
        ``stop`` is set; the files that changed (maybe none)."""
        deadline = time.monotonic() + max(0.0, timeout_s)
        while True:
            changed = self.look()
            left = deadline - time.monotonic()
            if changed or left <= 0 or (stop is not None and stop.is_set()):
                return changed
            pause = min(self.poll_s, left)
            if stop is not None:
                stop.wait(pause)
            else:
                time.sleep(pause)

    def growing(self) -> str | None:
        """The file the logger is writing: the last in order (None without files).

        In a folder the files before it have been closed by the rotation."""
        files = self.files()
        return files[-1] if files else None


def csv_snapshot(path: str | os.PathLike, into: str | os.PathLike) -> Path:
    """A copy of the CSV export ``path`` up to its last complete line, in the
    folder ``into`` under the same name (the tables name the source by it).

    The copy is replaced atomically, so a reader of it never sees half a line.
    """
    src = Path(path)
    dst_dir = Path(into)
    dst_dir.mkdir(parents=True, exist_ok=True)
    dst = dst_dir / src.name
    tmp = dst_dir / f".{src.name}.tmp"
    with open(src, "rb") as fin:
        size = os.fstat(fin.fileno()).st_size
        end = _last_newline(fin, size)
        fin.seek(0)
        with open(tmp, "wb") as fout:
            left = end
            while left > 0:
                block = fin.read(min(COPY_BLOCK, left))
                if not block:
                    break
                fout.write(block)
                left -= len(block)
    os.replace(tmp, dst)
    return dst


def _last_newline(fh, size: int) -> int:
    """Bytes up to and including the last ``\\n`` of a file of ``size`` bytes."""
    pos = size
    while pos > 0:
        start = max(0, pos - 65536)
        fh.seek(start)
        block = fh.read(pos - start)
        i = block.rfind(b"\n")
        if i >= 0:
            return start + i + 1
        pos = start
    return 0


def copy_beside(path: str | os.PathLike, into: str | os.PathLike) -> None:
    """Copy ``<stem>.machine.toml`` lying beside a CSV export next to its
    snapshot, where the reader looks for it."""
    src = Path(path)
    side = src.with_name(f"{src.stem}.machine.toml")
    if side.is_file():
        shutil.copyfile(side, Path(into) / side.name)

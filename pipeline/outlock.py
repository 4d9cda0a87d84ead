"""One ``analyze`` run per output folder at a time.

Two runs writing the same ``--out`` would each remove the other's temporary
files as stale and interleave their tables. The first run holds an exclusive
``flock`` on ``DIR/.analyze.lock`` until it ends (the system releases it if
the run is killed); a second run refuses at once, naming the holder, rather
than wait.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from .errors import PipelineError

LOCK_NAME = ".analyze.lock"


class LockedError(PipelineError):
    """The output folder is being written by another run."""


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
    except OSError:
        return ""
    return f" (process {text})" if text.isdigit() else ""


@contextlib.contextmanager
def out_dir_lock(out_dir: str | os.PathLike) -> Iterator[Path | None]:
    """Hold the output folder for this run.

    The folder is made if it can be; when it cannot (it is a file, no
    permission) nothing is locked and the caller's checks report why. Yields
    the lock file's path, or None.

    Raises
    ------
    LockedError
        Another run holds the folder: ``cannot write DIR: another analyze run
        ... is writing to this folder``.
    """
    d = Path(out_dir)
    try:
        d.mkdir(parents=True, exist_ok=True)
        fd = os.open(d / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        yield None
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise LockedError(f"cannot write {d}: another analyze run{_holder(fd)} is writing "
                              "to this folder; wait for it to end or choose another --out"
                              ) from None
        except OSError:
            pass  # a file system without locks: run as before, unprotected
        try:  # the holder's id, for the message of a second run; not needed for the lock
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except OSError:
            pass  # a full disk or a file size limit: the output writes will say so
        yield d / LOCK_NAME
    finally:
        os.close(fd)  # releases the lock

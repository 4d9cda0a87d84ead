"""Opening a log for reading: regular files only, never blocking, and the
digest of the bytes analyzed (a file still being written may grow)."""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path
from typing import BinaryIO

from ..errors import InputError


def open_regular(p: Path) -> BinaryIO:
    """``p`` opened for reading, refused unless it is a regular file.

    Opened without blocking (a named pipe put in its place since it was found
    would otherwise wait for a writer), then checked on the open file itself.
    """
    fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise InputError(p.name, "not a regular file: skipped without reading it")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def sha256_of(fh: BinaryIO, size: int) -> str:
    """sha256 of the first ``size`` bytes: what is read, even if the file grows."""
    h = hashlib.sha256()
    left = size
    while left > 0:
        data = fh.read(min(left, 1 << 20))
        if not data:
            break
        h.update(data)
        left -= len(data)
    return h.hexdigest()

"""The byte sink of a recording: a pipe Rerun writes into and a thread copying it to a file.

Rerun's own file sink, given a file on a full disk, only logs the failure on
its writer thread and leaves a cut file; here a failed write (no space, file
too large, read-only) is an ``OSError`` raised by :meth:`_PipeCopy.close`
(see :func:`pipeline.outputs.rerun.log.stream_rrd`).
"""

from __future__ import annotations

import contextlib
import errno
import os
import threading
from typing import BinaryIO

try:
    import fcntl
except ImportError:  # not on Windows
    fcntl = None

#: Bytes per read from the pipe Rerun writes into (and the pipe's buffer, where settable).
PIPE_CHUNK_BYTES = 1 << 20
#: Once Rerun has closed its end, at most one pipe buffer is left to copy (s);
#: a bound against a hang, never reached by a working disk.
PIPE_DRAIN_S = 120.0


def _fd_dir() -> str | None:
    """The folder whose entries open this process's file descriptors again
    (Linux, macOS; none on Windows)."""
    for d in ("/dev/fd", "/proc/self/fd"):
        if os.path.isdir(d):
            return d
    return None


class _PipeCopy:
    """A pipe whose read end a thread copies into ``fh``.

    After a failed write the pipe is still read to its end (the bytes dropped),
    so Rerun's writer never blocks on a full pipe; :meth:`close` then raises
    the write's ``OSError``.
    """

    def __init__(self, fh: BinaryIO) -> None:
        self._fh = fh
        self.error: Exception | None = None
        self._read_fd, self.write_fd = os.pipe()
        with contextlib.suppress(AttributeError, OSError):
            # Linux: a larger pipe means fewer, larger reads (AttributeError elsewhere)
            fcntl.fcntl(self.write_fd, fcntl.F_SETPIPE_SZ, PIPE_CHUNK_BYTES)
        self._thread = threading.Thread(target=self._copy, name="rrd-copy", daemon=True)
        self._thread.start()

    def _copy(self) -> None:
        try:
            while data := os.read(self._read_fd, PIPE_CHUNK_BYTES):
                if self.error is None:
                    try:
                        self._fh.write(data)
                    except (OSError, ValueError) as err:  # ValueError: fh closed after a stall
                        self.error = err
        except OSError as err:  # pragma: no cover - reading our own pipe
            self.error = self.error or err
        finally:
            os.close(self._read_fd)

    def close(self) -> None:
        """End of the stream (Rerun's end already closed); waits for the copy.

        Raises
        ------
        OSError
            A write to ``fh`` failed, or the copy did not finish in ``PIPE_DRAIN_S``.
        """
        os.close(self.write_fd)
        self._thread.join(PIPE_DRAIN_S)
        if self._thread.is_alive():
            raise OSError(errno.ETIMEDOUT, "the recording's bytes stopped reaching the file")
        if self.error is not None:
            raise self.error

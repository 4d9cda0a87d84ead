"""The output folder before any input is analyzed: its checks and the resume records.

Apart from :mod:`.writer` (whose public names these remain) because a run
needs them before its first input is read, and the writer's imports (the
tables' pyarrow, the report's matplotlib) take most of a second that reading
need not wait for.
"""

from __future__ import annotations

import os
from pathlib import Path

from .. import __version__
from ..errors import PipelineError
from .files import read_done, remove_stale_temps


class OutputError(PipelineError):
    """An output that cannot be written: ``cannot write PATH: REASON``."""

    def __init__(self, path: str | os.PathLike, reason: str):
        self.path = os.fspath(path)
        self.reason = reason
        super().__init__(f"cannot write {self.path}: {reason}")

    @classmethod
    def from_os_error(cls, err: OSError, default_path: str | os.PathLike) -> OutputError:
        path = err.filename if isinstance(err.filename, str) else default_path
        return cls(path, err.strerror or str(err))


def prepare_out_dir(out_dir: str | os.PathLike) -> Path:
    """Create the output folder (and parents) and remove what a killed run left there.

    Raises
    ------
    OutputError
        The folder cannot be made, is a file, or is not writable.
    """
    d = Path(out_dir)
    if d.exists() and not d.is_dir():
        raise OutputError(d, "it is a file, not a folder")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError.from_os_error(err, d) from None
    if not os.access(d, os.W_OK | os.X_OK):
        raise OutputError(d, "the output folder is not writable")
    remove_stale_temps(d)
    return d


def resumed(out_dir: str | os.PathLike, sha256: str,
            options: dict[str, object] | None = None) -> dict[str, object] | None:
    """The record of an input finished by an earlier run, if its outputs are complete
    and it was made with the same ``options``."""
    rec = read_done(out_dir, sha256, __version__) if sha256 else None
    if rec is None or rec.get("options", {}) != dict(options or {}):
        return None
    return rec

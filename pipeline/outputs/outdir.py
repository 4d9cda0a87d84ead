"""The output folder before any input is analyzed: its checks and the resume records.

Apart from :mod:`.writer` (whose public names these remain) because a run
needs them before its first input is read, and the writer's imports (the
tables' pyarrow, the report's matplotlib) take most of a second that reading
need not wait for.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from .. import __version__
from ..errors import PipelineError
from .files import DONE_VERSION, done_path, read_done, remove_stale_temps

#: The site's store, beside the record (``pipeline.site.store``, not loaded here).
SITE_DIR = "site"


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
    return resume_state(out_dir, sha256, options)[0]


def resume_state(out_dir: str | os.PathLike, sha256: str,
                 options: dict[str, object] | None = None
                 ) -> tuple[dict[str, object] | None, str | None]:
    """The record of an input finished by an earlier run, or None with the reason
    it cannot be used (None when there is no record at all).

    A record is used when this pipeline version made it, with the same
    ``options``, and every output it names (its ``.rrd``, parts and store
    files) is there.
    """
    if not sha256:
        return None, None
    try:
        doc = json.loads(done_path(out_dir, sha256).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None, None
    except (OSError, ValueError):
        return None, "its record cannot be read"
    if not isinstance(doc, dict):
        return None, "its record cannot be read"
    made = doc.get("pipeline_version")
    if doc.get("version") != DONE_VERSION or made != __version__:
        return None, f"made by pipeline {made} (record {doc.get('version')}), this is " \
                     f"{__version__} (record {DONE_VERSION})"
    if doc.get("options", {}) != dict(options or {}):
        return None, f"made with other options ({doc.get('options')}, now {dict(options or {})})"
    rec = read_done(out_dir, sha256, __version__)
    if rec is None:
        return None, "its outputs are incomplete"
    parts = rec.get("store", [])
    if not all((Path(out_dir) / SITE_DIR / str(p)).is_file() for p in parts):
        return None, "its files in the site's store are missing"
    return rec, None


def site_inputs(out_dir: str | os.PathLike) -> list[dict]:
    """The inputs the site in ``out_dir`` holds (its manifest, ``DIR/site/site.json``:
    ``sha256``, ``source``, ``path`` each), in order; none without one."""
    try:
        doc = json.loads((Path(out_dir) / SITE_DIR / "site.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    items = doc.get("inputs") if isinstance(doc, dict) else None
    return [i for i in items if isinstance(i, dict)] if isinstance(items, list) else []

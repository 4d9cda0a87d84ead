"""The inputs named on the command line: files as given, folders searched.

Only regular files are inputs. A path that looks like one (``*.mcap``,
``*.csv``) but is a named pipe, a socket or a device node, or a link that
leads nowhere or round in a loop, is skipped with its reason, so that the
summary can name it; it is never opened (opening a named pipe blocks until a
writer comes). Every test is ``lstat``/``stat``, which never block.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

from .errors import PipelineError

#: Inputs the folders are searched for (contract section 3).
INPUT_SUFFIXES = (".mcap", ".csv")
#: Names beside the logs that are not logs.
SKIP_SUFFIXES = (".machine.toml", ".truth.json")

_KINDS = ((stat.S_ISFIFO, "a named pipe"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISDIR, "a folder"))


@dataclass
class Inputs:
    """Regular files to analyze, in order, and ``(path, reason)`` of those skipped."""

    files: list[str] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)


def not_regular(path: str | os.PathLike) -> str | None:
    """Why ``path`` is not a regular file one can read (following links), or None."""
    try:
        mode = os.stat(path).st_mode
    except OSError as err:
        if os.path.islink(path):
            return f"a link that leads nowhere ({err.strerror or err})"
        if isinstance(err, FileNotFoundError):
            return "no such file"
        return f"cannot be examined: {err.strerror or err}"
    if stat.S_ISREG(mode):
        return None
    kind = next((what for test, what in _KINDS if test(mode)), "not a regular file")
    return f"not a regular file ({kind}): skipped without opening it"


def _candidate(root: Path, f: Path) -> bool:
    """A name the folder search looks at: an input suffix, not hidden, not a side file."""
    return (f.suffix.lower() in INPUT_SUFFIXES and not f.name.endswith(SKIP_SUFFIXES)
            and not any(part.startswith(".") for part in f.relative_to(root).parts))


def _walk(root: Path) -> list[Path]:
    """Every name under ``root`` (links to folders not followed: no loops), sorted."""
    out = []
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        dirnames[:] = [d for d in dirnames if not d.startswith(".")]
        out.extend(Path(dirpath) / n for n in filenames)
        # a link to a folder is listed among dirnames, never entered: name it too
        out.extend(Path(dirpath) / d for d in dirnames if os.path.islink(Path(dirpath) / d))
    return sorted(out, key=str)


def find_inputs(paths: list[str]) -> Inputs:
    """The input files named by ``paths``, and the paths skipped with their reason.

    Folders yield their ``*.mcap`` and ``*.csv`` regular files, sorted by path,
    hidden files and folders skipped; a path named twice is analyzed once. A
    named file is taken whatever its suffix (the reader says if it cannot read
    it), unless it is not a regular file.

    Raises
    ------
    PipelineError
        A path that does not exist.
    """
    out = Inputs()
    seen: set[str] = set()
    for p in paths:
        path = Path(p)
        if path.is_dir():
            found = [f for f in _walk(path) if _candidate(path, f)]
        elif path.exists() or path.is_symlink():
            found = [path]
        else:
            raise PipelineError(f"{p}: no such file or folder")
        for f in found:
            why = not_regular(f)
            key = os.path.realpath(f) if why is None else os.path.abspath(f)
            if key in seen:
                continue
            seen.add(key)
            if why is None:
                out.files.append(str(f))
            else:
                out.skipped.append((str(f), why))
    return out

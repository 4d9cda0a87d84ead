"""Atomic file writes into the output folder, output names, and resume records.

Every output is written to a temporary file in the output folder and renamed
into place (``os.replace``), so an interrupted run leaves only complete files.
A finished input leaves ``DIR/.done/<sha256>.json`` (its summary entry and
table rows), which ``--resume`` reads instead of analyzing the input again,
beside its parts too large to hold in memory until the end of the run
(``<sha256>.section.html``, its report section; ``<sha256>.track.npz``, its
stiffness-track columns), each named in the record and written before it.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from pathlib import Path

from ..io.atomic import (
    atomic_open,
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    file_sha256,
)

__all__ = ["atomic_open", "atomic_path", "atomic_write_bytes", "atomic_write_text",
           "done_part", "done_path", "file_sha256", "output_stems", "read_done",
           "remove_stale_temps", "write_done"]

DONE_DIR = ".done"
#: 2: the report section and the track columns in files beside the record;
#: 3: the pass rows and cell passes in the site's store (``DIR/site``).
DONE_VERSION = 3
#: The record's keys naming its parts' files (in ``.done``).
PART_KEYS = ("section_file", "track_file")
#: A temporary file of :func:`atomic_path` for one of the run's outputs
#: (``.NAME.XXXXXXXX.tmp``, possibly nested when a writer stages its own temp).
_TEMP_NAME = re.compile(r"\..+\.(?:rrd|json|geojson|csv|parquet|html|npz)(?:\.[a-z0-9_]{8}\.tmp)+")


def remove_stale_temps(out_dir: str | os.PathLike) -> list[Path]:
    """Remove the temporary files a killed run left in ``out_dir`` and its ``.done``.

    Only names of the atomic writer's form for the run's own outputs are
    touched (one run writes into a folder at a time); returns what was removed.
    """
    removed = []
    for d in (Path(out_dir), Path(out_dir) / DONE_DIR):
        try:
            entries = list(os.scandir(d))
        except OSError:
            continue
        for e in entries:
            if _TEMP_NAME.fullmatch(e.name) and e.is_file(follow_symlinks=False):
                try:
                    os.unlink(e.path)
                except FileNotFoundError:
                    continue
                removed.append(Path(e.path))
    return removed


def output_stems(paths: Sequence[str | os.PathLike], sha256s: Sequence[str]) -> list[str]:
    """One output name stem per input, unique within the run.

    The input's file stem (``run7.mcap`` -> ``run7``); when two inputs share a
    stem, the later ones get their suffix (``run7.csv``) and, if still taken,
    the first 8 digits of their sha256. Only the name part is used, so an
    output never lands outside the output folder.
    """
    used: set[str] = set()
    out = []
    for p, sha in zip(paths, sha256s, strict=True):
        name = Path(p).name or "input"
        stem = Path(name).stem or "input"
        for cand in (stem, name, f"{stem}-{(sha or 'nosha')[:8]}"):
            if cand not in used and not cand.startswith("."):
                break
        else:  # pragma: no cover - three distinct names cannot all be taken twice
            cand = f"{stem}-{len(used)}"
        used.add(cand)
        out.append(cand)
    return out


def done_path(out_dir: str | os.PathLike, sha256: str) -> Path:
    return Path(out_dir) / DONE_DIR / f"{sha256}.json"


def done_part(out_dir: str | os.PathLike, sha256: str, suffix: str) -> Path:
    """Where a finished input's part ``suffix`` (``section.html``, ``track.npz``)
    is kept: ``DIR/.done/<sha256>.<suffix>`` (the folder made if needed)."""
    d = Path(out_dir) / DONE_DIR
    d.mkdir(parents=True, exist_ok=True)
    return d / f"{sha256}.{suffix}"


def write_done(out_dir: str | os.PathLike, sha256: str, record: dict) -> None:
    """Record a finished input (written last, after its ``.rrd``)."""
    d = Path(out_dir) / DONE_DIR
    d.mkdir(parents=True, exist_ok=True)
    doc = {"version": DONE_VERSION, "sha256": sha256, **record}
    # NaN stays NaN (Python's JSON extension) and key order is kept: rows must come
    # back bit for bit, columns in the same order
    atomic_write_text(done_path(out_dir, sha256), json.dumps(doc) + "\n")


def read_done(out_dir: str | os.PathLike, sha256: str, pipeline_version: str) -> dict | None:
    """The record of a finished input, or None when it is missing or not complete.

    Complete means: the record parses, was written by this pipeline version,
    and the ``.rrd`` it names exists in the output folder.
    """
    p = done_path(out_dir, sha256)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("version") != DONE_VERSION:
        return None
    if doc.get("sha256") != sha256 or doc.get("pipeline_version") != pipeline_version:
        return None
    rrd = doc.get("rrd")
    if not isinstance(rrd, str) or not (Path(out_dir) / Path(rrd).name).is_file():
        return None
    if not isinstance(doc.get("rows"), list) or not isinstance(doc.get("entry"), dict):
        return None
    for key in PART_KEYS:  # a part named must be there
        name = doc.get(key)
        if name is not None and not (isinstance(name, str) and
                                     (Path(out_dir) / DONE_DIR / Path(name).name).is_file()):
            return None
    return doc

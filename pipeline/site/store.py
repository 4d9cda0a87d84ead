"""The site's store: a Parquet dataset of pass rows and cell passes, and its manifest.

Layout under ``DIR/site/`` (hive partitions, which ``duckdb`` and pyarrow read
in place)::

    site.json                                       the manifest: grid, inputs in order
                                                    (each one's files and header)
    passes/day=YYYY-MM-DD/machine=SLUG/SHA256.parquet       one row per pass
    cell_passes/day=YYYY-MM-DD/machine=SLUG/SHA256.parquet  one row per cell and pass

``day`` is the UTC date of the input's first sample; ``machine`` a file-name
safe form of its ``machine_id`` (the id itself is the ``machine_id`` column:
it is free text, never trusted as a file name). One file per input and table,
named by the input's sha256, written atomically; an input analysed again
replaces its files, and files of inputs that the manifest no longer names are
removed at the end of the run, so the dataset always holds exactly the site.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import os
import re
from collections.abc import Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..io.atomic import atomic_path, atomic_write_text

SITE_DIR = "site"
MANIFEST = "site.json"
TABLES = ("passes", "cell_passes")
MANIFEST_VERSION = 1
_SAFE = re.compile(r"[^A-Za-z0-9._-]+")


def machine_slug(machine_id: str | None) -> str:
    """A partition value for ``machine_id``: its safe characters (at most 32) and
    8 hex digits of its digest, so that two ids never share a folder."""
    text = str(machine_id or "")
    safe = _SAFE.sub("_", text).strip("._")[:32] or "unnamed"
    return f"{safe}-{hashlib.sha256(text.encode()).hexdigest()[:8]}"


def day_of(t0_ns: int) -> str:
    """The UTC date (``YYYY-MM-DD``) of an epoch time in ns; ``1970-01-01``
    for a clock that is not absolute (a CSV export's seconds from its start)."""
    try:
        return (dt.datetime(1970, 1, 1, tzinfo=dt.UTC)
                + dt.timedelta(microseconds=int(t0_ns) // 1000)).strftime("%Y-%m-%d")
    except (OverflowError, ValueError):
        return "1970-01-01"


def site_dir(out_dir: str | os.PathLike) -> Path:
    return Path(out_dir) / SITE_DIR


def part_path(table: str, day: str, machine_id: str | None, sha256: str) -> str:
    """The file of one input's ``table``, relative to ``DIR/site``."""
    return f"{table}/day={day}/machine={machine_slug(machine_id)}/{sha256}.parquet"


def write_part(out_dir: str | os.PathLike, rel: str, table: pa.Table) -> None:
    """Write one input's table atomically (its folders made as needed)."""
    path = site_dir(out_dir) / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def parts_present(out_dir: str | os.PathLike, rels: Sequence[str]) -> bool:
    return all((site_dir(out_dir) / r).is_file() for r in rels)


def glob(out_dir: str | os.PathLike, table: str) -> str:
    """The dataset's files of ``table`` as a glob for ``read_parquet``."""
    return os.fspath(site_dir(out_dir) / table / "**" / "*.parquet")


def has_table(out_dir: str | os.PathLike, table: str) -> bool:
    root = site_dir(out_dir) / table
    return root.is_dir() and any(root.rglob("*.parquet"))


def prune(out_dir: str | os.PathLike, keep: set[str]) -> list[Path]:
    """Remove the files (and emptied folders) whose sha256 is not in ``keep``,
    and the temporary files of a killed run."""
    removed = []
    for table in TABLES:
        root = site_dir(out_dir) / table
        if not root.is_dir():
            continue
        for p in sorted(root.rglob("*.parquet")):
            if p.stem not in keep:
                p.unlink(missing_ok=True)
                removed.append(p)
        for p in sorted(root.rglob(".*.tmp")):  # what a killed run left (one run at a time)
            p.unlink(missing_ok=True)
            removed.append(p)
        for d in sorted((d for d in root.rglob("*") if d.is_dir()), reverse=True):
            try:
                d.rmdir()  # only when empty
            except OSError:
                pass
    return removed


def read_manifest(out_dir: str | os.PathLike) -> dict | None:
    """The site's manifest, or None when there is none (or it cannot be read)."""
    try:
        doc = json.loads((site_dir(out_dir) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("version") != MANIFEST_VERSION:
        return None
    if not isinstance(doc.get("inputs"), list):
        return None
    return doc


def write_manifest(out_dir: str | os.PathLike, inputs: Sequence[dict],
                   grid: dict | None) -> None:
    """The manifest: the site's inputs in order (``sha256``, ``source``, ``path``)
    and its grid (``epsg``, ``cell_m``; None before any input with position)."""
    d = site_dir(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    doc = {"version": MANIFEST_VERSION, "grid": grid, "inputs": list(inputs)}
    atomic_write_text(d / MANIFEST, json.dumps(doc, indent=1) + "\n")

"""What ``live`` writes into ``DIR`` after every pass, and what lets it resume.

After each analysed pass, the output folder's tables are rewritten over every
file of the source so far, each atomically (temporary file, then rename:
:mod:`pipeline.io.atomic`), through the writers ``analyze`` uses:
``passes.csv`` and ``.parquet`` (:func:`~pipeline.outputs.tables.passes.write_tables`),
``k1_track.*`` (:func:`~pipeline.outputs.tables.track.write_track_tables`),
``summary.json`` (:func:`~pipeline.outputs.tables.summary.write_summary`, with a
``live`` section saying the tables are provisional). Between passes, the
provisional track of the pass being driven goes to ``k1_track_open.csv`` and
``.parquet`` (:func:`write_open_track`), removed when ``live`` ends. The map of a log with
position is the site's, rebuilt from its store by the final analysis when
``live`` ends.

The resume state is ``DIR/.live/state.json``: per file, the passes already
announced, and for a file the logger has closed its record (summary entry,
rows, map; its track columns in ``<name>.track.npz``), so a restarted run
neither announces a pass twice nor analyses a closed file again. A row is
keyed by its file and pass index, so the tables never hold a pass twice.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pyarrow.parquet as pq

from .. import __version__
from ..io.atomic import atomic_open, atomic_path, atomic_write_text
from ..outputs.tables.passes import pass_row, write_tables
from ..outputs.tables.summary import input_entry, summary_doc, write_summary
from ..outputs.tables.track import (
    load_track_columns,
    save_track_columns,
    track_columns,
    track_table,
    write_track_csv,
    write_track_tables,
)

LIVE_DIR = ".live"
#: The provisional track of the passes still being driven (``k1_track``'s
#: columns), ``.csv`` and ``.parquet``.
OPEN_TRACK = "k1_track_open"
STATE_NAME = "state.json"
STATE_VERSION = 1


def _plain(row: dict) -> dict:
    return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in row.items()}


def open_columns(source: str, t0_ns: int, ot) -> dict:
    """The track columns of one open pass (:class:`~pipeline.live.open_pass.OpenTrack`)."""
    p = SimpleNamespace(result=SimpleNamespace(pass_no=ot.pass_no, track=ot.track))
    return track_columns(SimpleNamespace(source=source, t0_ns=int(t0_ns), passes=[p]))


def write_open_track(out_dir: Path, parts: list[dict]) -> None:
    """``k1_track_open.csv`` and ``.parquet``: the open passes' provisional
    points (header only when no pass is open), each written atomically."""
    table = track_table(parts)
    with atomic_open(out_dir / f"{OPEN_TRACK}.csv", "wb") as fh:
        write_track_csv(fh, table)
    with atomic_path(out_dir / f"{OPEN_TRACK}.parquet") as tmp:
        pq.write_table(table, tmp, compression="zstd")


def record_of(fr, rrd_name: str) -> dict:
    """The record of one file's results: summary entry, rows, track columns, map."""
    rec = {"entry": input_entry(fr, rrd_name),
           "rows": [_plain(pass_row(p.result, fr.t0_ns)) for p in fr.passes],
           "track": track_columns(fr)}
    return rec


class LiveStore:
    """The output folder of a live run and its resume state.

    Parameters
    ----------
    out_dir : path-like
        The output folder (made by the caller).
    options : dict
        What else decides the results (machine file, mapping, map options):
        a state saved under other options is not resumed.
    """

    def __init__(self, out_dir: str | os.PathLike, options: dict) -> None:
        self.out_dir = Path(out_dir)
        self.live_dir = self.out_dir / LIVE_DIR
        self.options = dict(options)
        self.state = self._load()

    def _load(self) -> dict:
        fresh = {"state_version": STATE_VERSION, "pipeline_version": __version__,
                 "options": self.options, "files": {}}
        try:
            doc = json.loads((self.live_dir / STATE_NAME).read_text("utf-8"))
        except (OSError, ValueError):
            return fresh
        same = (doc.get("state_version") == STATE_VERSION
                and doc.get("pipeline_version") == __version__
                and doc.get("options") == self.options)
        return doc if same else fresh

    def reported(self, name: str) -> set[int]:
        """Pass indices of file ``name`` announced by an earlier run."""
        return set(self.state["files"].get(name, {}).get("reported", []))

    def closed_record(self, name: str, size: int, mtime_ns: int) -> dict | None:
        """The record of a file closed in an earlier run, if it has not changed since."""
        f = self.state["files"].get(name, {})
        if not f.get("closed") or f.get("size") != size or f.get("mtime_ns") != mtime_ns:
            return None
        try:
            rec = json.loads((self.live_dir / f"{name}.json").read_text("utf-8"))
            rec["track"] = load_track_columns(self.live_dir / f"{name}.track.npz")
        except (OSError, ValueError, KeyError):
            return None
        return rec

    def note(self, name: str, reported: set[int], record: dict | None = None,
             size: int = 0, mtime_ns: int = 0) -> None:
        """Save what a restart needs of file ``name``: the passes announced, and
        the record of a file the logger has closed."""
        self.live_dir.mkdir(exist_ok=True)
        entry = {"reported": sorted(int(k) for k in reported)}
        if record is not None:
            save_track_columns(self.live_dir / f"{name}.track.npz", record["track"])
            kept = {k: v for k, v in record.items() if k != "track"}
            atomic_write_text(self.live_dir / f"{name}.json", json.dumps(kept))
            entry.update(closed=True, size=int(size), mtime_ns=int(mtime_ns))
        self.state["files"][name] = entry
        atomic_write_text(self.live_dir / STATE_NAME, json.dumps(self.state, indent=1))

    def write(self, records: list[dict], growing: str | None, run_time_s: float) -> dict:
        """Rewrite the tables, summary and map over ``records`` (files in
        order); returns the summary document."""
        rows = [r for rec in records for r in rec["rows"]]
        doc = summary_doc([rec["entry"] for rec in records], run_time_s=run_time_s)
        doc["live"] = {
            "provisional": True,
            "growing_file": growing,
            "updated_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ"),
            "note": "written by `live` while the logger writes; replaced by the offline "
                    "analysis of the final files when `live` ends",
        }
        write_tables(self.out_dir, rows)
        write_track_tables(self.out_dir, [rec["track"] for rec in records])
        write_summary(self.out_dir, doc)
        # the map is the site's (pipeline.site): built from its store by the
        # final analysis when live ends, not provisionally per pass
        return doc

    def clear(self) -> None:
        """Remove the resume state (the run ended and the final analysis is in),
        and the provisional track of the open passes (none is open any more)."""
        shutil.rmtree(self.live_dir, ignore_errors=True)
        for ext in (".csv", ".parquet"):
            (self.out_dir / f"{OPEN_TRACK}{ext}").unlink(missing_ok=True)

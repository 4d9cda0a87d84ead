"""Writing a run's outputs: per input its ``.rrd`` and resume record, then the tables.

Per finished input: ``DIR/<stem>.rrd``, then its report section and stiffness-track
points (``DIR/.done/<sha256>.section.html`` and ``.track.npz``, kept on disk
rather than in memory until the end of the run) and ``DIR/.done/<sha256>.json``
(its summary entry, table rows and the names of those two files). At the end of the run (or when
it is interrupted): ``passes.csv``, ``passes.parquet``, ``summary.json`` and
``report.html`` over every input finished so far, in input order, and for
inputs with position the map files (:mod:`.map.files`).

Every file is written atomically, so a failed write (full disk, no permission)
or a killed run leaves each output either complete or as it was; a failure is
raised as :class:`OutputError` naming the file. The output folder's checks and
the resume records live in the light :mod:`.outdir` (re-exported here), so a
run reaches its first input before the tables' and the report's imports.
"""

from __future__ import annotations

import contextlib
import dataclasses
import multiprocessing
import os
import signal
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .. import __version__, hooks
from ..results.file import FileResult
from ..site import build as site_build

# the outputs' Rerun package (not the SDK): the SDK loads only where a recording
# is written (``rerun.log`` at the call), not to resume, nor for a Dask client
# that only collects
from . import rerun
from .files import DONE_DIR, PART_KEYS, atomic_open, atomic_path, done_part, write_done
from .map.files import write_map_files
from .outdir import OutputError, prepare_out_dir, resumed
from .pass_view import file_views
from .report import site as report_site
from .report.page import Section, file_section, write_report, write_section
from .tables.passes import pass_row, write_tables
from .tables.summary import _json_safe, input_entry, summary_doc, write_summary
from .tables.track import (
    load_track_columns,
    save_track_columns,
    track_columns,
    write_track_tables,
)

__all__ = ["OutputError", "finish_input", "finish_run", "prepare_out_dir", "resumed"]


def _plain_row(row: dict[str, object]) -> dict[str, object]:
    return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in row.items()}


#: What a Rerun recording file starts with, and what its footer ends with
#: (followed by the footer's 4-byte version).
RRD_MAGIC = b"RRF2"
#: The parts of a resume record kept in files beside it (``.done/<sha256>.SUFFIX``).
SECTION_SUFFIX, TRACK_SUFFIX = "section.html", "track.npz"
RRD_FOOTER_END = b"RRF2FOOT"


def _rrd_complete(path: Path) -> bool:
    """Whether the recording at ``path`` is whole: Rerun's header at the start,
    the end of its footer at the end.

    Every byte is written by :mod:`.rerun.log` itself, so a failed write is an
    ``OSError`` before this check; the check guards against a stream Rerun did
    not finish (a cut file has no footer, which Rerun writes last, on
    ``disconnect``). Only those bytes are read: opening the recording with
    Rerun's reader decodes all of it, and Rerun's allocator keeps that memory
    (about 70 MB for a 3-hour log's recording).
    """
    tail = len(RRD_FOOTER_END) + 4
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(RRD_MAGIC))
            if fh.seek(0, os.SEEK_END) < len(RRD_MAGIC) + tail:
                return False
            fh.seek(-tail, os.SEEK_END)
            end = fh.read(tail)
    except OSError:
        return False
    return head == RRD_MAGIC and end.startswith(RRD_FOOTER_END)


def _write_rrd(path: Path, fr: FileResult, sweeps=None) -> None:
    """The ``.rrd`` into a hidden staging file, checked whole, then renamed into place.

    Raises
    ------
    OutputError
        Naming ``path`` with the system's reason (``No space left on device``,
        ``File too large``, ``Read-only file system``); no file is left behind.
    """
    try:
        with atomic_path(path) as stage:
            try:
                with hooks.stage("rerun"):
                    rerun.log.write_rrd(stage, fr, sweeps)
            except RuntimeError as err:  # Rerun failing to open its sink
                raise OutputError(path, str(err)) from None
            if not _rrd_complete(stage):
                raise OutputError(path, "the recording is incomplete (no footer)")
    except OSError as err:
        raise OutputError.from_os_error(err, path) from None


def _rrd_child(path: Path, fr: FileResult, sweeps, send) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and waits
    try:
        _write_rrd(path, fr, sweeps)
    except OutputError as err:
        send.send(err.reason)
    except BaseException as err:  # noqa: BLE001 - told to the parent, in words
        send.send(f"{type(err).__name__}: {err}")
    else:
        send.send(None)
    finally:
        send.close()


def _rrd_beside(path: Path, fr: FileResult, sweeps) -> Callable[[], None]:
    """Start writing the ``.rrd`` in a forked process (Rerun is imported and
    runs there, beside the report drawn here); returns the function that waits
    for it and raises its :class:`OutputError`."""
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_rrd_child, args=(path, fr, sweeps, send), daemon=True)
    proc.start()
    send.close()

    def wait() -> None:
        try:
            reason = recv.recv()
        except EOFError:  # the process died without a word (killed)
            reason = "the process writing it ended without finishing"
        finally:
            recv.close()
            proc.join()
        if reason is not None:
            raise OutputError(path, reason)
    return wait


def finish_input(out_dir: str | os.PathLike, fr: FileResult, stem: str,
                 options: dict[str, object] | None = None,
                 rrd_beside: bool = False) -> dict[str, object]:
    """Write one input's ``.rrd`` (and its resume record when it was read).

    ``options`` are the command-line choices that shape the results (the
    ``--machine`` file); a later ``--resume`` reuses the record only under the
    same options. ``rrd_beside``: write the ``.rrd`` in a forked process while
    this one draws the report (a core to spare); the files are the same.

    Returns the record the end of the run needs: ``entry``, ``rows``, ``rrd``,
    ``section``.

    Raises
    ------
    OutputError
        A file cannot be written; it is then left as it was before.
    """
    rrd = f"{stem}.rrd"
    views = file_views(fr)  # made during the analysis (or here, from whole passes)
    fr = dataclasses.replace(fr, views=tuple(views))
    # the fit's comparison, drawn in both the recording and the report
    sweeps = [v.sweeps for v in views]
    del views
    if rrd_beside:
        wait = _rrd_beside(Path(out_dir) / rrd, fr, sweeps)
    else:
        _write_rrd(Path(out_dir) / rrd, fr, sweeps)
    try:
        fr = dataclasses.replace(fr, views=())  # drawn: the report has their sweeps
        rows = [site_build.site_row(_plain_row(pass_row(p.result, fr.t0_ns)), fr.machine)
                for p in fr.passes]
        record = {"entry": input_entry(fr, rrd), "rows": rows, "rrd": rrd,
                  **_parts(out_dir, fr, rows, sweeps), "pipeline_version": __version__,
                  "options": dict(options or {})}
    except BaseException:
        if rrd_beside:  # not left running behind this failure
            try:
                wait()
            except OutputError:
                pass  # this failure is the one to tell
        raise
    if rrd_beside:
        try:
            wait()
        except OutputError:
            _drop_parts(out_dir, record)  # no record will name them
            raise
    if _kept(fr):
        try:
            # the site's store first: the record names its files
            record.update(site_build.input_parts(out_dir, fr, rows))
            write_done(out_dir, fr.sha256, record)
        except OSError as err:
            raise OutputError.from_os_error(err, Path(out_dir) / ".done") from None
    return record


def _kept(fr: FileResult) -> bool:
    """Whether the input gets a resume record (it was read, and has a digest)."""
    return bool(fr.ok and fr.sha256)


def _parts(out_dir: str | os.PathLike, fr: FileResult, rows, sweeps) -> dict[str, object]:
    """The report section and the track columns of an input, as the record keeps them.

    For an input with a resume record they go to files beside it (named in the
    record, written before it), so that a long log's (about 90 MB of figures
    and 70 MB of points for ten hours) is not held until the end of the run;
    the section is written as it is drawn. Otherwise (nothing analysed) the
    section is kept as text and there are no points.
    """
    if not _kept(fr):
        return {"section": file_section(fr, rows, sweeps)}
    section = done_part(out_dir, fr.sha256, SECTION_SUFFIX)
    track = done_part(out_dir, fr.sha256, TRACK_SUFFIX)
    try:
        with (atomic_open(section, "w", encoding="utf-8", newline="") as fh,
              hooks.stage("report_section")):
            write_section(fh, fr, rows, sweeps)
        save_track_columns(track, track_columns(fr))
    except OSError as err:
        raise OutputError.from_os_error(err, section) from None
    return {"section_file": section.name, "track_file": track.name}


def _drop_parts(out_dir: str | os.PathLike, record: dict[str, object]) -> None:
    """Remove the part files of a record that is not written (and ``.done``
    when nothing else is there): a failed input leaves no file behind."""
    done = Path(out_dir) / DONE_DIR
    for key in PART_KEYS:
        name = record.get(key)
        if isinstance(name, str):
            with contextlib.suppress(OSError):
                (done / Path(name).name).unlink()
    with contextlib.suppress(OSError):
        done.rmdir()  # only when empty


def _section_of(out_dir: str | os.PathLike, rec: dict[str, object]) -> Section:
    """A record's report section: its file in ``.done``, or its text."""
    name = rec.get("section_file")
    if isinstance(name, str):
        return Path(out_dir) / DONE_DIR / Path(name).name
    return str(rec["section"])


def _track_of(out_dir: str | os.PathLike, rec: dict[str, object]) -> dict:
    """A record's track columns, read from their file (none for an input
    without a record)."""
    name = rec.get("track_file")
    if not isinstance(name, str):
        return {}
    return load_track_columns(Path(out_dir) / DONE_DIR / Path(name).name)


def finish_run(out_dir: str | os.PathLike, records: Sequence[dict[str, object]], *,
               run_time_s: float | None = None, interrupted: bool = False,
               not_run: Sequence[str] = (), site: dict | None = None) -> dict[str, object]:
    """Write the tables, summary and report over the finished inputs; returns the summary.

    ``records`` are every input of the site (``DIR/site``), in order; the map
    is rebuilt from the site's store (:func:`pipeline.site.build.finish_site`,
    with ``site``: ``lot``, the targets and the run's record).

    Raises
    ------
    OutputError
        A file cannot be written (each file is either new and whole or as it was).
    """
    doc = summary_doc([rec["entry"] for rec in records], run_time_s=run_time_s,  # type: ignore[misc]
                      interrupted=interrupted, not_run=not_run)
    outcome = None
    try:
        outcome = site_build.finish_site(out_dir, records, site)
        doc["site"] = _json_safe(outcome.doc)
        # the summary first, so that no table is newer than the summary beside it
        # (a run stopped between them leaves no table without its summary)
        write_summary(out_dir, doc)
        write_tables(out_dir, site_build.rows_in_lots(records, outcome.pass_lots))
        write_track_tables(out_dir, [_track_of(out_dir, rec) for rec in records])
        first = report_site.site_outputs(out_dir, records, outcome)
        write_report(out_dir, [_section_of(out_dir, rec) for rec in records], first)
        write_map_files(out_dir, outcome.site, outcome.roll_again)
    except OSError as err:
        raise OutputError.from_os_error(err, out_dir) from None
    finally:
        if outcome is not None and outcome.site is not None:
            outcome.site.close()
    return doc

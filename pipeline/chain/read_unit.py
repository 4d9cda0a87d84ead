"""Reading the unit of work of the per-file task: one recording, of one file
or of a logger's rotated files (:mod:`pipeline.rotation`).

The files of a recording across files are read one after the other and
joined (:func:`pipeline.io.join.join_recordings`) before the passes are
found. A file that cannot be read is left out with a warning naming it and
its reason: the good files beside it keep their data.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..io.join import join_recordings
from ..rotation import Unit


def _file(path: str, sha256: str, status: str, **more: object) -> dict[str, object]:
    return {"file": Path(path).name, "path": path, "sha256": sha256, "status": status, **more}


def _first_s(rec) -> float:
    """The time of a file's first sample (s from its time zero)."""
    firsts = [c.t0_s for c in rec.channels.values() if len(c)]
    if rec.speed is not None and rec.speed.t_s.size:
        firsts.append(float(rec.speed.t_s[0]))
    return min(firsts, default=0.0)


def read_unit(unit: Unit, machine_file, input_file, notes: list[str], read_one: Callable):
    """The recording of ``unit``: ``(recording, files, failure)``.

    Parameters
    ----------
    unit : Unit
        Two files or more, in time order.
    machine_file, input_file
        ``--machine`` and ``--input``, for each file.
    notes : list of str
        The numeric warnings met while reading.
    read_one : callable
        ``read_one(path, machine_file, input_file, notes, t_zero_ns) ->
        (recording, failed result)`` (:func:`pipeline.chain.steps_file.read_log`).
        The files after the first are read with the first's time zero, so
        their times, in their warnings' words too, count from the
        recording's start.

    Returns
    -------
    recording : Recording or None
        None when no file could be read.
    files : tuple of dict
        Per file its name, path, sha256, status (``read``, ``failed``, with
        ``reason``) and the span it covers in the recording (s).
    failure : FileResult or None
        The first file's failure, when no file could be read.
    """
    parts, files, failure = [], [], None
    for path, sha in zip(unit.paths, unit.sha256s, strict=True):
        rec, failed = read_one(path, machine_file, input_file, notes,
                               parts[0].t0_ns if parts else None)
        if failed is not None:
            files.append(_file(path, sha or failed.sha256, "failed", reason=failed.reason))
            failure = failure or failed
        else:
            parts.append(rec)
            files.append(_file(path, rec.sha256, "read"))
    if not parts:
        return None, tuple(files), failure
    t0_ns = min(p.t0_ns for p in parts)
    spans = iter([((p.t0_ns - t0_ns) / 1e9 + _first_s(p), (p.t0_ns - t0_ns) / 1e9 + p.t_end_s)
                  for p in parts])  # before the join moves the channels out
    rec = join_recordings(parts, unit.sha256)
    del parts
    for f in files:
        if f["status"] == "read":
            f["t_start_s"], f["t_end_s"] = next(spans)
        else:
            rec.warn(f"{f['file']}: cannot be read ({f['reason']}): the recording goes on "
                     "without it")
    return rec, tuple(files), None

"""``summary.json``: per input its sha256, status, passes, warnings and parameters used.

Everything here is strict JSON (NaN becomes null). The ``run`` section holds
the only value that changes from one run to the next (the run time).
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from collections.abc import Mapping, Sequence

import numpy as np

from ... import __version__
from ...results.file import FileResult
from ..files import atomic_write_text
from ..warning_lines import warning_lines

SUMMARY_VERSION = 1


def _json_safe(v: object) -> object:
    """NaN/inf to None, numpy scalars and arrays to Python, recursively."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, Mapping):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple | np.ndarray):
        return [_json_safe(x) for x in v]
    return v


def input_entry(fr: FileResult, rrd_name: str) -> dict[str, object]:
    """The summary entry of one input."""
    statuses = Counter(p.result.status for p in fr.passes)
    entry: dict[str, object] = {
        "source": fr.source,
        "path": fr.path,
        "sha256": fr.sha256,
        "status": fr.status,
        "reason": fr.reason,
        "format": fr.format,
        "duration_s": fr.duration_s,
        "pass_count": len(fr.passes),
        "pass_status": dict(sorted(statuses.items())),
        # one line per cause (the count the terminal, report and recording show),
        # then every warning as the analysis told it
        "warnings": warning_lines(fr.warnings, fr.source),
        "warnings_detail": list(fr.warnings),
        "pipeline_version": __version__,
        "parameters": {
            "machine": fr.machine,
            "machine_source": fr.machine_source,
            "pickup_lag_s": fr.pickup_lag_s,
            "pickup_lag_std_s": fr.pickup_lag_std_s,
        },
        "processing": list(fr.processing),
        "rrd": rrd_name,
    }
    # the input files of the recording (one, or a logger's rotated files)
    entry["files"] = list(fr.files) or [{"file": fr.source, "path": fr.path,
                                         "sha256": fr.sha256, "status": fr.status}]
    if fr.apart:  # why a neighbouring file is a recording of its own
        entry["kept_apart"] = list(fr.apart)
    if fr.lot_map is not None:  # the lot's statistics (logs with position)
        entry["map"] = dict(fr.lot_map.stats)
    return _json_safe(entry)  # type: ignore[return-value]


def input_files(entries: Sequence[Mapping[str, object]]) -> list[dict[str, object]]:
    """Every input file, in the order of the recordings, with the recording it
    joined (the ``source`` of its first file) and its place in it."""
    out = []
    for e in entries:
        files = e.get("files") or [{"file": e.get("source"), "path": e.get("path"),
                                    "sha256": e.get("sha256"), "status": e.get("status")}]
        for k, f in enumerate(files, start=1):  # type: ignore[arg-type]
            out.append({"file": f.get("file"), "path": f.get("path"), "sha256": f.get("sha256"),
                        "recording": e.get("source"), "part": k, "parts": len(files),
                        "status": f.get("status")})
    return out


def summary_doc(entries: Sequence[Mapping[str, object]], *, run_time_s: float | None = None,
                interrupted: bool = False, not_run: Sequence[str] = ()) -> dict[str, object]:
    """The whole ``summary.json`` document from the input entries, in input order."""
    failed = [e for e in entries if e.get("status") != "read"]
    warnings = [w for e in entries for w in e.get("warnings", [])]
    warnings += [f"{e.get('source')}: cannot be read: {e.get('reason')}" for e in failed]
    statuses: Counter = Counter()
    for e in entries:
        statuses.update(e.get("pass_status", {}))
    files = input_files(entries)
    doc = {
        "summary_version": SUMMARY_VERSION,
        "pipeline_version": __version__,
        "inputs": list(entries),
        "files": files,
        "totals": {
            "inputs": len(entries),
            "read": len(entries) - len(failed),
            "failed": len(failed),
            "files": len(files),
            # files left out of a recording that was read (their reason is a warning)
            "files_failed": sum(1 for e in entries if e.get("status") == "read"
                                for f in e.get("files") or () if f.get("status") == "failed"),
            "passes": sum(int(e.get("pass_count", 0)) for e in entries),
            "pass_status": dict(sorted(statuses.items())),
        },
        "warnings": warnings,
        "run": {
            "complete": not interrupted,
            "not_run": list(not_run),
            "run_time_s": None if run_time_s is None else round(run_time_s, 3),
        },
    }
    return _json_safe(doc)  # type: ignore[return-value]


def write_summary(out_dir: str | os.PathLike, doc: Mapping[str, object]) -> None:
    """Write ``summary.json`` atomically (strict JSON, sorted nowhere: input order kept)."""
    text = json.dumps(doc, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    atomic_write_text(os.path.join(os.fspath(out_dir), "summary.json"), text)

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

from .. import __version__
from .file_result import FileResult
from .files import atomic_write_text
from .warning_lines import warning_lines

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
            **fr.extra,
        },
        "processing": list(fr.processing),
        "rrd": rrd_name,
    }
    if fr.lot_map is not None:  # the lot's statistics (logs with position)
        entry["map"] = dict(fr.lot_map.stats)
    return _json_safe(entry)  # type: ignore[return-value]


def summary_doc(entries: Sequence[Mapping[str, object]], *, run_time_s: float | None = None,
                interrupted: bool = False, not_run: Sequence[str] = ()) -> dict[str, object]:
    """The whole ``summary.json`` document from the input entries, in input order."""
    failed = [e for e in entries if e.get("status") != "read"]
    warnings = [w for e in entries for w in e.get("warnings", [])]
    warnings += [f"{e.get('source')}: cannot be read: {e.get('reason')}" for e in failed]
    statuses: Counter = Counter()
    for e in entries:
        statuses.update(e.get("pass_status", {}))
    doc = {
        "summary_version": SUMMARY_VERSION,
        "pipeline_version": __version__,
        "inputs": list(entries),
        "totals": {
            "inputs": len(entries),
            "read": len(entries) - len(failed),
            "failed": len(failed),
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

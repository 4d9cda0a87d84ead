"""``python -m benchmarks.peaks``: the 10-hour and 24-hour peaks of ``analyze`` alone.

The same measurement as ``python -m benchmarks.run --full`` makes after its
other figures (:func:`benchmarks.sidebyside.peak_of_analyze`, under
``/usr/bin/time -v``), for when the long runs are wanted apart from the rest.
The figures go to ``peaks.json`` beside ``RESULTS.md``, each with the time it
was measured; ``make bench`` reports them (dated) until a newer measurement
replaces them, and when ``results.json`` is already there, it and
``RESULTS.md`` are updated at once.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
from pathlib import Path

from . import inputs, report, sidebyside

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent
LOGS = {"ten_hours_peak": ("ten_hours_protobuf", inputs.REPEATS_10H),
        "day_peak": ("day_protobuf", inputs.REPEATS_24H)}


def measure(which: list[str], log=print) -> dict:
    """``{label: peak record}`` for the labels in ``which`` (keys of ``LOGS``)."""
    paths = inputs.ensure_inputs(log=log, day="day_peak" in which)
    out = {}
    for label in which:
        key, times = LOGS[label]
        rel = str(paths[key].relative_to(ROOT))
        log(f"analyze {rel} under /usr/bin/time -v")
        e = sidebyside.peak_of_analyze(rel, str(ROOT))
        e["measured_utc"] = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
        e["repeats_of_the_hour"] = times
        out[label] = e
        log(f"{label}: {e['maxrss_mb']:.0f} MB peak, {e['wall_s']:.0f} s")
    return out


def merge(folder: Path, peaks: dict) -> None:
    """Into ``peaks.json``, and into ``results.json``/``RESULTS.md`` when present."""
    pj = folder / "peaks.json"
    old = json.loads(pj.read_text(encoding="utf-8")) if pj.exists() else {}
    old.update(peaks)
    pj.write_text(json.dumps(old, indent=1) + "\n", encoding="utf-8")
    rj = folder / "results.json"
    if not rj.exists():
        return
    r = json.loads(rj.read_text(encoding="utf-8"))
    r.setdefault("memory", {}).update({k: {**v, "carried": True} for k, v in old.items()})
    report.write(r, folder)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.peaks", description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=sorted(LOGS), action="append",
                    help="measure only this one (repeatable); default both")
    ap.add_argument("--out", metavar="DIR", default=None, help="default: benchmarks/")
    args = ap.parse_args(argv)
    peaks = measure(args.only or list(LOGS), log=lambda m: print(m, file=sys.stderr, flush=True))
    merge(Path(args.out or HERE), peaks)
    return 0


if __name__ == "__main__":
    sys.exit(main())

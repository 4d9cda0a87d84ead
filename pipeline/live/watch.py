"""``DIR`` as a dashboard polling it sees it: the provisional track of the
open pass, for the tests and the benchmark of ``live``.

:class:`OpenTrackWatcher` reads ``k1_track_open.csv`` every 50 ms in a thread
and notes when each point (by its UTC time) first appeared, and its row as
first shown. :func:`track_latencies` turns that into seconds from the chunk
holding the point's drum sample reaching the file
(:attr:`pipeline.live.replay.Replay.flushes`) to the point;
:func:`open_against_final` compares the points with the final
``k1_track.csv``. Standard library only.
"""

from __future__ import annotations

import bisect
import csv
import datetime as dt
import io
import threading
import time
from pathlib import Path

from .store import OPEN_TRACK


def utc_ns(utc: str) -> int:
    """``2026-06-01T08:00:29.140000Z`` as integer nanoseconds since 1970."""
    t = dt.datetime.strptime(utc, "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=dt.UTC)
    return round(t.timestamp() * 1e6) * 1000


class OpenTrackWatcher:
    """Reads ``DIR/k1_track_open.csv`` every ``period_s`` (started at once).

    Attributes
    ----------
    first : dict
        UTC time of a point with a value -> monotonic time it first appeared.
    rows : dict
        UTC time -> the point's row as first shown.
    torn : int
        Reads that found a file not ending in a newline (a half-written one).
    """

    def __init__(self, out_dir: str | Path, period_s: float = 0.05) -> None:
        self.path = Path(out_dir) / f"{OPEN_TRACK}.csv"
        self.period_s = period_s
        self.first: dict[str, float] = {}
        self.rows: dict[str, dict] = {}
        self.torn = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="watch", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.is_set():
            self.read()
            time.sleep(self.period_s)

    def read(self) -> None:
        """One look at the file."""
        try:
            text = self.path.read_text()
        except FileNotFoundError:
            return
        now = time.monotonic()
        if text and not text.endswith("\n"):
            self.torn += 1
            return
        for r in csv.DictReader(io.StringIO(text)):
            if r["k1_n_per_m"] and r["t_utc"]:
                self.first.setdefault(r["t_utc"], now)
                self.rows.setdefault(r["t_utc"], r)

    def close(self) -> None:
        """Stop the thread."""
        self.stop.set()
        self.thread.join()


def track_latencies(watch: OpenTrackWatcher, flushes) -> list[float]:
    """Per provisional point: seconds from the chunk holding its drum sample
    reaching the file to the point in ``k1_track_open.csv``.

    ``flushes``: ``(monotonic time, file, latest log time in ns)`` per chunk,
    in order (:attr:`pipeline.live.replay.Replay.flushes`).
    """
    out = []
    for utc, seen in watch.first.items():
        t_ns = utc_ns(utc)
        flushed = next((t for t, _f, last in flushes if last >= t_ns), None)
        if flushed is not None:
            out.append(seen - flushed)
    return out


def _nearest(final: list, times: list[int], t_ns: int, within_ns: int) -> dict | None:
    i = bisect.bisect_left(times, t_ns)
    near = [j for j in (i - 1, i) if 0 <= j < len(times) and abs(times[j] - t_ns) <= within_ns]
    return min((final[j] for j in near), key=lambda f: abs(f[0] - t_ns))[1] if near else None


def open_against_final(watch: OpenTrackWatcher, final_csv: str | Path,
                       match_ns: int = 50_000_000) -> dict:
    """The provisional points as first shown, against the final track's point
    nearest in time (within ``match_ns``, half the track's step: the open
    pass's steady part may start a frame apart from the closed one's): how
    many have one (``matched``), the same flag, and ``k1`` inside its 95 %
    interval; ``flag_changes`` counts the flags that changed
    (``provisional->final (provisional basis)``)."""
    text = Path(final_csv).read_text()
    final = sorted((utc_ns(r["t_utc"]), r) for r in csv.DictReader(io.StringIO(text))
                   if r["t_utc"])
    times = [t for t, _ in final]
    n: dict = {"points": 0, "matched": 0, "same_flag": 0, "inside": 0, "flag_changes": {}}
    for utc, r in watch.rows.items():
        n["points"] += 1
        f = _nearest(final, times, utc_ns(utc), match_ns)
        if f is None or not f["k1_n_per_m"]:
            continue
        n["matched"] += 1
        n["same_flag"] += r["flag"] == f["flag"]
        if r["flag"] != f["flag"]:
            change = f"{r['flag']}->{f['flag']} ({r['basis']})"
            n["flag_changes"][change] = n["flag_changes"].get(change, 0) + 1
        k1 = float(r["k1_n_per_m"])
        n["inside"] += float(f["k1_low_n_per_m"]) <= k1 <= float(f["k1_high_n_per_m"])
    return n

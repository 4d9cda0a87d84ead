"""The ``live`` command: analyse a log while the logger writes it.

:func:`run_live` holds the output folder (as ``analyze`` does), then loops:
wait for the source to grow (:class:`~pipeline.live.source.LogSource`, a
bounded poll), read the file that grew as far as it is flushed
(:func:`pipeline.io.read`), analyse the passes that closed
(:class:`~pipeline.live.state.LiveFile`) and rewrite the tables
(:class:`~pipeline.live.store.LiveStore`). In a folder, a file is closed once
a later one appears (the logger rotated): it is read a last time and kept as
its record.

A read costs time in proportion to the file (it is read whole each time, the
reader of a cut file being the one that knows the format): the next read of a
file waits for four times the last one's cost, so reading takes at most a
fifth of a core and a logger that rotates its files keeps the cost bounded.
After a read, the pass still open is tracked on the data so far
(:mod:`pipeline.live.open_pass`, into ``k1_track_open.*``), held to the same
share of its own.

Ctrl-C (or SIGTERM), or ``--idle-exit S`` seconds without growth, ends the
loop; then the offline analysis of the final files
(:func:`pipeline.batch.run_analyze`) writes ``DIR`` as ``analyze SOURCE
--out DIR`` does, ``.rrd`` included, and the resume state is removed. A second
Ctrl-C stops at once (exit 130) and leaves the resume state.
"""

from __future__ import annotations

import argparse
import os
import signal
import threading
import time
from pathlib import Path

# the package: the offline analysis at the end (``pipeline.batch``) loads when
# the loop ends, and the stream only with --serve (``live.stream``)
import pipeline

from .. import fit, io, live, outputs, results, segment, spectral, tracking
from ..errors import PipelineError
from ..model import MachineError
from ..outlock import LockedError, out_dir_lock
from ..outputs import outdir
from .say import Terminal, current_line, pass_line
from .source import LogSource, copy_beside, csv_snapshot
from .state import LiveFile
from .store import LIVE_DIR, LiveStore, open_columns, record_of, write_open_track

EXIT_OK, EXIT_WRITE_FAILED, EXIT_INTERRUPTED = 0, 3, 130
#: Share of the time a growing file's reading may take (see the module doc).
READ_DUTY = 0.2
#: Longest wait between two looks at the loop's deadlines (s).
MAX_WAIT_S = 1.0
SNAPSHOT_DIR = "snap"


def preload() -> None:
    """Load the stages before the first pass closes, not when it does (a few
    seconds of imports would add to its latency)."""
    for package, names in ((io, ("read",)), (io.mcap, ("reader",)),
                           (segment, ("split_passes", "pass_quality")),
                           (tracking, ("file_lag", "track_pass", "order_amplitudes")),
                           (spectral, ("response_curves", "indicators", "judged_indicators")),
                           (fit, ("fit_pass", "complete_tracks", "compaction_curve",
                                  "track_file", "track_points", "amplitude")),
                           (outputs, ("pass_view",)), (results, ("file",))):
        for name in names:
            getattr(package, name)


class _Stop:
    """SIGINT and SIGTERM: the first asks the loop to end cleanly, a second
    SIGINT interrupts at once."""

    def __init__(self) -> None:
        self.event = threading.Event()

    def __call__(self, signum, frame) -> None:
        if self.event.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.event.set()


def _options(args) -> tuple[dict, dict]:
    """The options that decide the results, and the map's options."""
    map_options = {}
    for attr, key in (("cell", "cell_m"), ("target_k1", "target_k1_n_per_m"),
                      ("target_passes", "target_passes")):
        value = getattr(args, attr, None)
        if value is not None:
            map_options[key] = value
    options = {"machine": None if args.machine is None else str(args.machine)}
    if args.input is not None:
        options["input"] = str(args.input)
    if map_options:
        options["map"] = dict(map_options)
    return options, map_options


class LiveRun:
    """One live run's files, their analyses and their records."""

    def __init__(self, args, out_dir: Path, say: Terminal, view=None) -> None:
        self.args = args
        self.say = say
        self.view = view
        self.src = LogSource(args.source, poll_s=getattr(args, "poll", None) or 0.25)
        options, self.map_options = _options(args)
        self.store = LiveStore(out_dir, options)
        self.snap_dir = out_dir / LIVE_DIR / SNAPSHOT_DIR
        self.files: dict[str, LiveFile] = {}
        self.records: dict[str, dict] = {}  # path -> record, in the order first seen
        self.closed: set[str] = set()
        self.due: dict[str, float] = {}  # path -> monotonic time its next read may start
        self.open_due: dict[str, float] = {}  # path -> when its open pass may be tracked again
        self.errors: dict[str, str] = {}
        self.open: dict[str, dict] = {}  # path -> track columns of its open pass
        self.earlier: list = []  # pass results of the file closed last (open passes' basis)
        self.t_start = time.monotonic()

    def _read(self, path: str):
        """The recording of ``path`` as far as it is written, or None (told once)."""
        try:
            target = path
            if Path(path).suffix.lower() == ".csv":
                target = csv_snapshot(path, self.snap_dir)
                copy_beside(path, self.snap_dir)
            rec = io.read(target, machine_file=self.args.machine, input_file=self.args.input)
        except (PipelineError, MachineError, OSError) as err:
            # a file just opened by the logger may not hold a message yet
            if self.errors.get(path) != str(err):
                self.errors[path] = str(err)
                self.say.line(f"waiting for {Path(path).name}: {err}")
            return None
        self.errors.pop(path, None)
        return rec

    def _file(self, path: str) -> LiveFile:
        if path not in self.files:
            name = Path(path).name
            self.files[path] = LiveFile(path, self.map_options, self.store.reported(name))
        return self.files[path]

    def step(self, path: str, final: bool = False) -> None:
        """Read ``path``, analyse its passes that closed (all of them when
        ``final``: the logger closed the file), write and tell them, then
        track the pass still open (:meth:`_open_pass`)."""
        t0 = time.monotonic()
        rec = self._read(path)
        self._due(self.due, path, t0)
        if rec is None:
            return
        lf = self._file(path)
        new = lf.update(rec, final)
        if new or path not in self.records:
            self.records[path] = record_of(lf.fr, None)
            self._write()
            self._announce(path, lf)
        rpm = None
        if rec.speed is not None and rec.speed.rpm.size:
            rpm = float(rec.speed.rpm[-1])
        text = current_line(rec.source, lf.open_window, lf.end_s, rpm)
        self.say.live(text)
        if self.view is not None:
            if new:
                self.view.passes(lf.fr, new)
                self.view.table([r for rec_ in self.records.values() for r in rec_["rows"]])
            self.view.current(rec, text)
        if time.monotonic() >= self.open_due.get(path, 0.0) or new:
            t1 = time.monotonic()
            self._open_pass(path, rec, lf)
            self._due(self.open_due, path, t1)

    @staticmethod
    def _due(due: dict, path: str, t0: float) -> None:
        """When the next read (or open-pass track) of ``path`` may start: the
        last one's cost, since ``t0``, held to :data:`READ_DUTY`."""
        cost = time.monotonic() - t0
        due[path] = time.monotonic() + cost * (1.0 / READ_DUTY - 1.0)

    def _open_pass(self, path: str, rec, lf: LiveFile) -> None:
        """The provisional track of the pass still open in ``path``, into
        ``k1_track_open.*`` and the live view (the table rewritten only when
        it changes)."""
        try:
            ot = lf.open_track(rec, self.earlier)
        except Exception as err:  # noqa: BLE001 - the closed pass is analysed anyway
            ot = None
            if self.errors.get(f"open:{path}") != str(err):
                self.errors[f"open:{path}"] = str(err)
                self.say.line(f"{rec.source}: open pass not tracked: "
                              f"{type(err).__name__}: {err}")
        if ot is None and path not in self.open:
            return
        if ot is None:
            self.open.pop(path)
        else:
            self.open[path] = open_columns(rec.source, rec.t0_ns, ot)
        write_open_track(self.store.out_dir, list(self.open.values()))
        if self.view is not None and ot is not None:
            self.view.open_track(rec.source, rec.t0_ns, ot)

    def _announce(self, path: str, lf: LiveFile) -> None:
        rows = {r["pass"]: r for r in self.records[path]["rows"]}
        for k in lf.unreported():
            if k in rows:
                self.say.line(pass_line(rows[k]))
        self.store.note(Path(path).name, lf.reported)

    def _write(self) -> None:
        growing = self.src.growing()
        self.store.write(list(self.records.values()),
                         None if growing is None else Path(growing).name,
                         run_time_s=time.monotonic() - self.t_start)

    def close_file(self, path: str) -> None:
        """A file the logger rotated away from: its record, kept for a restart."""
        st = os.stat(path)
        name = Path(path).name
        kept = self.store.closed_record(name, st.st_size, st.st_mtime_ns)
        if kept is not None:
            self.records[path] = kept
            self._write()
        else:
            self.step(path, final=True)  # read whole, the logger is done with it
            lf = self.files.get(path)
            if lf is not None and path in self.records:
                self.store.note(name, lf.reported, self.records[path], st.st_size,
                                st.st_mtime_ns)
        lf = self.files.pop(path, None)  # its analysis let go: only its record is kept
        if lf is not None and lf.fr is not None and lf.fr.passes:
            self.earlier = [p.result for p in lf.fr.passes]
        if self.open.pop(path, None) is not None:
            write_open_track(self.store.out_dir, list(self.open.values()))
        self.closed.add(path)

    def loop(self, stop: threading.Event, idle_exit_s: float | None) -> None:
        """Follow the source until ``stop`` is set or it is idle ``idle_exit_s``."""
        pending: set[str] = set()
        while not stop.is_set():
            now = time.monotonic()
            wait = min([MAX_WAIT_S] + [max(0.0, self.due.get(p, 0.0) - now) for p in pending])
            pending.update(self.src.wait(wait if pending else MAX_WAIT_S, stop))
            files = self.src.files()
            for path in files[:-1] if self.src.is_folder else ():
                if path not in self.closed:
                    pending.discard(path)
                    self.close_file(path)
            for path in sorted(pending):
                if path in self.closed:
                    pending.discard(path)
                elif time.monotonic() >= self.due.get(path, 0.0) and not stop.is_set():
                    pending.discard(path)
                    self.step(path)
            if idle_exit_s is None:
                continue
            # a fresh look: the steps above may have taken longer than the idle time
            pending.update(self.src.look())
            if not pending and self.src.idle_s() >= idle_exit_s:
                return


def _final_args(args) -> argparse.Namespace:
    """The ``analyze SOURCE --out DIR`` that ends a live run."""
    return argparse.Namespace(
        paths=[str(args.source)], out=args.out, machine=args.machine, input=args.input,
        workers=1, scheduler=None, cell=getattr(args, "cell", None),
        target_k1=getattr(args, "target_k1", None),
        target_passes=getattr(args, "target_passes", None), spot_tests=None,
        quiet=args.quiet, resume=False)


def _serve(args, say: Terminal):
    """The proxy and the stream of ``--serve`` (None, None without)."""
    if not getattr(args, "serve", False):
        return None, None
    proxy = live.stream.Proxy(args.bind, args.port)
    try:
        view = live.stream.LiveView(proxy.url)
    except BaseException:
        proxy.stop()
        raise
    say.line(f"live view: rerun --connect {proxy.url}")
    return proxy, view


def run_live(args) -> int:
    """The ``live`` command.

    Parameters
    ----------
    args : argparse.Namespace
        ``source`` (a log file or a folder), ``out``, ``idle_exit`` (s or
        None), ``serve``, ``bind``, ``port``, ``machine``, ``input``,
        ``cell``, ``quiet``.

    Returns
    -------
    int
        The final analysis's exit code (0 when every input was read, as
        ``analyze``); 3 when the output folder cannot be written or another
        run holds it; 130 after a second Ctrl-C.
    """
    say = Terminal(args.quiet)
    stop = _Stop()
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    proxy = view = None
    try:
        try:
            with out_dir_lock(args.out):
                out_dir = outdir.prepare_out_dir(args.out)
                proxy, view = _serve(args, say)
                preload()
                run = LiveRun(args, out_dir, say, view)
                say.line(f"following {args.source} into {out_dir} (Ctrl-C ends it)")
                run.loop(stop.event, args.idle_exit)
                say.close()
                store, seen = run.store, bool(run.src.files())
        except (LockedError, outdir.OutputError) as err:
            say.close()
            say.quiet = False
            say.line(f"error: {err}")
            return EXIT_WRITE_FAILED
        for s, h in previous.items():  # the final analysis handles Ctrl-C itself
            signal.signal(s, h)
        if not seen:
            say.line(f"no log appeared in {args.source}; nothing to analyse")
            return 1
        say.line("source idle or stopped: the final analysis of the whole log")
        code = int(pipeline.batch.run_analyze(_final_args(args)))
        if code in (EXIT_OK, 1):  # the final analysis is in DIR (1: an input unreadable)
            store.clear()
        return code
    except KeyboardInterrupt:
        say.close()
        return EXIT_INTERRUPTED
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        if view is not None:
            view.close()
        if proxy is not None:
            proxy.stop()

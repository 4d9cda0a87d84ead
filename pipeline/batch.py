"""The ``analyze`` command: the inputs serial, in local processes or on Dask.

:func:`run_analyze` finds the inputs, groups them into recordings (a file,
or a logger's rotated files: :mod:`pipeline.rotation`), runs the per-recording
task (:func:`pipeline.chain.analyze_file`, the declared chain, here, in local processes or on
a Dask cluster) and writes every output from this process
(:mod:`pipeline.outputs.writer`). With ``--workers N`` and one recording, the
workers share its passes instead.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from pathlib import Path

# the writer (pyarrow, matplotlib, rerun), the progress line and the lot file
# load through their packages on first use (``outputs.writer``, ``site.lots``),
# so that reading the first input does not wait for them; the output folder's
# light helpers are needed first
from . import batch_site, discovery, hooks, outputs, rotation, site
from .chain import run_units
from .chain.steps_file import failed_file, sha_or_empty
from .outlock import LockedError, out_dir_lock
from .outputs import files, outdir


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform
    tells it, else the machine's count): ``analyze``'s default workers."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # no affinity on this platform
        return max(1, os.cpu_count() or 1)


def find_inputs(paths: list[str]) -> list[str]:
    """The input files named by ``paths``: files as given, folders searched recursively.

    Only regular files (:func:`pipeline.discovery.find_inputs` also gives the
    paths skipped, with their reason).

    Raises
    ------
    PipelineError
        A path that does not exist.
    """
    return discovery.find_inputs(paths).files


#: ``analyze`` exit codes (contract section on exit codes; 2 is a usage error).
EXIT_OK, EXIT_INPUT_FAILED, EXIT_WRITE_FAILED, EXIT_INTERRUPTED = 0, 1, 3, 130


class _CtrlC:
    """Ctrl-C for a run: raised where it lands, held while files that belong
    together are written (:meth:`held`), and remembered (:attr:`seen`).

    Held, it is delivered after the block (an input's ``.rrd`` and record,
    the end-of-run tables, summary and report are each whole). Remembered,
    because Python prints and drops a ``KeyboardInterrupt`` that lands inside
    a garbage-collection callback (a weak reference's, a ``__del__``), which
    an analysis in this process meets often: the run would go on as if never
    interrupted, with a traceback on stderr. The run stops at the next
    finished input instead, and the dropped one is not printed.
    """

    def __init__(self) -> None:
        self.seen = False
        self._held = 0

    def __call__(self, signum, frame) -> None:
        self.seen = True
        if not self._held:
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def held(self):
        """Ctrl-C waits for the block, and is raised after it."""
        self._held += 1
        try:
            yield
        finally:
            self._held -= 1
        if self.seen and not self._held:
            raise KeyboardInterrupt


@contextlib.contextmanager
def _ctrl_c():
    """A :class:`_CtrlC` as the SIGINT handler for the block: in the main
    thread, and only where Ctrl-C raises at all (a run started with SIGINT
    ignored keeps ignoring it, and the handler, never called, holds nothing)."""
    handler = _CtrlC()
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield handler
        return
    previous = signal.signal(signal.SIGINT, handler)
    previous_hook = sys.unraisablehook

    def unraisable(info) -> None:  # the dropped Ctrl-C is remembered, not a defect
        if not (handler.seen and isinstance(info.exc_value, KeyboardInterrupt)):
            previous_hook(info)

    sys.unraisablehook = unraisable
    try:
        yield handler
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.unraisablehook = previous_hook


def _write_failed(err, n_done: int, n_inputs: int, quiet: bool) -> int:
    """One line on stderr for an output that cannot be written; the exit code."""
    # printed even with --quiet: the run stopped and its outputs are incomplete
    kept = f"; {n_done} of {n_inputs} inputs finished before (kept for --resume)" if n_done else ""
    sys.stderr.write(f"error: {err}{kept}\n")
    return EXIT_WRITE_FAILED


def run_analyze(args) -> int:
    """The ``analyze`` command.

    Parameters
    ----------
    args : argparse.Namespace
        ``paths`` (list of files or folders), ``out`` (output folder),
        ``machine`` (file, ``paper`` or None), ``input`` (mapping file or None),
        ``workers`` (local processes),
        ``scheduler`` (Dask address or None), ``quiet``, ``resume``.

    Returns
    -------
    int
        0 when every input was read, 1 when some input could not be read,
        3 when an output cannot be written (full disk, no permission: one line
        on stderr names the file; the run stops, every file in the output
        folder is whole, and the finished inputs are kept for ``--resume``),
        130 when interrupted (the outputs then cover the finished inputs).
        Another run writing to the same ``--out`` makes this one refuse at once
        (exit 3, ``cannot write DIR: another analyze run ...``). Paths that are
        not regular files are never opened; ``summary.json`` names each with
        its reason, as an input that cannot be read.
    """
    found = discovery.find_inputs(list(args.paths))
    quiet = bool(args.quiet)
    if getattr(args, "lot", None):  # a bad lot file stops the run before any analysis
        site.lots.read_lots(args.lot)
    try:
        with out_dir_lock(args.out):
            return _run_analyze(args, found, quiet)
    except LockedError as err:
        return _write_failed(err, 0, len(found.files), quiet)


def _skipped_record(path: str, why: str) -> dict:
    """The summary and report record of a path skipped without being opened."""
    fr = failed_file(path, "", f"{Path(path).name}: {why}")
    return {"entry": outputs.tables.summary.input_entry(fr, None), "rows": [], "rrd": None,
            "section": outputs.report.page.file_section(fr, [])}


def _map_options(args) -> dict:
    """``--cell``, ``--target-k1``, ``--target-passes``, ``--spot-tests`` as given
    (defaults left out; the spot tests' path absolute, for workers elsewhere)."""
    out = {}
    for attr, key in (("cell", "cell_m"), ("target_k1", "target_k1_n_per_m"),
                      ("target_passes", "target_passes"), ("spot_tests", "spot_tests")):
        value = getattr(args, attr, None)
        if value is not None:
            out[key] = os.path.abspath(value) if key == "spot_tests" else value
    return out


def _run_analyze(args, found: discovery.Inputs, quiet: bool) -> int:
    """:func:`run_analyze` once the output folder is held."""
    t_start = time.monotonic()
    for path, why in found.skipped:
        if not quiet:
            sys.stderr.write(f"skipped: {path}: {why}\n")
    try:
        out_dir = outdir.prepare_out_dir(args.out)
    except outdir.OutputError as err:
        return _write_failed(err, 0, len(found.files), quiet)
    machine = getattr(args, "machine", None)
    # the unit of work is a recording: a file, or a logger's rotated files
    units = rotation.group_inputs(found.files, [sha_or_empty(p) for p in found.files], machine)
    units, duplicates, joined = batch_site.site_units(args, out_dir, units, machine)
    inputs = [u.path for u in units]  # each recording by its first file
    stems = files.output_stems(inputs, [u.sha256 for u in units])
    input_file = getattr(args, "input", None)
    map_options = _map_options(args)
    options = _run_options(machine, input_file, map_options)
    records, todo, stale = _resumed(args, out_dir, units, options)
    for path, why in [*duplicates, *stale, *joined.warnings]:
        if not quiet:
            sys.stderr.write(f"warning: {Path(path).name}: {why}\n")
    site_options = batch_site.site_options(args, map_options, inputs, records,
                                           [(i, u.path) for i, u in todo], stale,
                                           duplicates, joined)
    site_options["places"] = [u.sha256 for u in units]  # the run's order, kept if interrupted
    n_resumed = len(records)
    workers = int(getattr(args, "workers", None) or usable_cores())
    scheduler = getattr(args, "scheduler", None)
    results = run_units.results(todo, machine, input_file, map_options, workers, scheduler)
    say = outputs.terminal.Progress(len(inputs), out_dir, quiet, None if scheduler else workers)
    # one input and workers to spare: its .rrd is written beside its report
    spare_core = not scheduler and workers > 1 and len(todo) == 1
    say.start([Path(u.path).name for _, u in todo], n_resumed)
    with _ctrl_c() as ctrl_c:
        interrupted, write_error = _finish_inputs(results, records, say, out_dir, stems,
                                                  options, inputs, spare_core, ctrl_c)
        n_done = sum(1 for r in records.values() if r["entry"].get("status") == "read")
        batch_site.keep_replaced(out_dir, records, joined.replaced, options)
        if write_error is not None:
            # the end-of-run files are left as they were: each is whole, and
            # --resume finishes the batch once the output folder takes files again
            return _write_failed(write_error, n_done, len(inputs), quiet)
        return _finish_run(out_dir, records, found, inputs, t_start, interrupted, say,
                           n_resumed, n_done, quiet, ctrl_c, site_options)


def _run_options(machine, input_file, map_options: dict) -> dict:
    """What else decides an input's results; a resumed record must match it."""
    options = {"machine": None if machine is None else str(machine)}
    if input_file is not None:
        options["input"] = str(input_file)
    if map_options:  # a resumed record must have been mapped the same way
        options["map"] = dict(map_options)
    return options


def _resumed(args, out_dir, units: list[rotation.Unit], options: dict):
    """The records kept from an earlier run (``--resume``), by recording index,
    the (index, unit) of the recordings still to analyse (a recording that a
    new file continues has another digest: it is analysed again), and the
    (path, why) of those analysed again although a record was there (another
    pipeline version, other options, outputs missing)."""
    records: dict[int, dict] = {}
    todo = []
    stale = []
    for i, unit in enumerate(units):
        rec, why = (outdir.resume_state(out_dir, unit.sha256, options)
                    if getattr(args, "resume", False) else (None, None))
        if rec is not None:
            records[i] = rec
        else:
            todo.append((i, unit))
            if why is not None:
                stale.append((unit.path, f"analysed again: its earlier result was {why}"))
    return records, todo, stale


def _finish_inputs(results, records: dict[int, dict], say, out_dir, stems: list[str],
                   options: dict, inputs: list[str], spare_core: bool, ctrl_c: _CtrlC):
    """Write each input's files and record as its result comes (into ``records``).

    Returns
    -------
    interrupted : bool
        Ctrl-C stopped the run.
    write_error : OutputError or None
        The output that could not be written; no input after it was written.
    """
    n_passes = sum(len(r["rows"]) for r in records.values())
    interrupted = False
    write_error = None
    try:
        for i, fr in results:
            if ctrl_c.seen:  # raised where Python dropped it
                raise KeyboardInterrupt
            try:
                # Ctrl-C waits for the input's files: its .rrd and record exist together
                with ctrl_c.held(), hooks.stage("tables"):
                    # the writer loads here, with the first finished input
                    records[i] = outputs.writer.finish_input(out_dir, fr, stems[i], options,
                                                             rrd_beside=spare_core)
            except outdir.OutputError as err:
                write_error = err  # a full disk fails every input after it: stop here
                break
            n_passes += len(fr.passes)
            say.finished(records[i]["entry"], Path(inputs[i]).name, n_passes)
            # the next input is analysed, and the end-of-run files are written,
            # without this one's analysis held (hundreds of MB for a long log)
            del fr
        if ctrl_c.seen:  # dropped during the last input
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        interrupted = True
    finally:
        results.close()  # stops the workers of a run that ends early
        say.close()
    return interrupted, write_error


def _finish_run(out_dir, records: dict[int, dict], found: discovery.Inputs, inputs: list[str],
                t_start: float, interrupted: bool, say, n_resumed: int, n_done: int,
                quiet: bool, ctrl_c: _CtrlC, site_options: dict) -> int:
    """Write the end-of-run tables, summary and report; the exit code."""
    ordered = [records[i] for i in sorted(records)] + [_skipped_record(p, why)
                                                       for p, why in found.skipped]
    not_run = [Path(p).name for i, p in enumerate(inputs) if i not in records]
    if interrupted:  # their places in the site, for --resume to keep this run's order
        places = site_options["places"]
        site_options = {**site_options, "pending": [(i, places[i], p) for i, p in enumerate(inputs)
                                                    if i not in records and places[i]]}
    try:
        with ctrl_c.held(), hooks.stage("tables"):
            doc = outputs.writer.finish_run(out_dir, ordered,
                                            run_time_s=time.monotonic() - t_start,
                                            interrupted=interrupted, not_run=not_run,
                                            site=site_options)
    except outdir.OutputError as err:
        return _write_failed(err, n_done, len(inputs), quiet)
    except KeyboardInterrupt:  # the deferred Ctrl-C, delivered once the files are whole
        interrupted = True
    totals = doc["totals"]
    say.end(doc, n_resumed, interrupted, not_run)
    if interrupted:
        return EXIT_INTERRUPTED
    return EXIT_INPUT_FAILED if totals["failed"] or totals.get("files_failed") else EXIT_OK

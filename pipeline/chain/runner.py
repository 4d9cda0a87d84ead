"""The one runner of the declared chain (:mod:`pipeline.chain.declared`).

:func:`analyze_file` runs one recording through every stage: in this process
or with its passes shared among local processes (:mod:`pipeline.pass_pool`).
It owns what is not any stage's business: failure isolation (a stage failing
on one pass never sinks the file, and a bad input becomes a ``failed``
result with the reason, never an exception), the numeric warnings turned into
diagnostics, the timing hooks (:mod:`pipeline.hooks`), single-threaded BLAS and the
C heap's trimming. :func:`analyze_pass` is the per-pass part, which ``live``
runs as each pass closes.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import math
import traceback

import lazy_loader as lazy

# the outputs' drawing helpers load once a file reaches its passes
# (``outputs.pass_view`` at the call)
from .. import hooks, outputs, pass_pool, rotation
from ..numeric import numeric_warnings
from ..results.file import STATUS_READ, FileResult, PassAnalysis
from ..results.fit import CONTRACT_COLUMNS, PassResult
from . import declared, steps_file
from .told import Told

# proxies: ``analyze`` imports this module before it reads the first input, and
# these are needed only once a file's analysis starts (BLAS pinning)
scipy = lazy.load("scipy")
threadpoolctl = lazy.load("threadpoolctl")

ANALYSIS_FAILED = "analysis failed"
_BLAS_PINNED = False


def single_threaded_blas() -> None:
    """Run BLAS on one thread in this process, once.

    Multi-threaded BLAS sums in an order that depends on the thread count, so
    the last bits of a fit would differ between this process and a Dask worker
    (whose nanny starts it with ``OPENBLAS_NUM_THREADS=1``); and on the fits'
    tiny matrices extra threads only spin. Files and passes, not BLAS calls,
    are the unit of parallel work here.
    """
    global _BLAS_PINNED
    if _BLAS_PINNED:
        return
    _BLAS_PINNED = True
    getattr(scipy, "linalg")  # noqa: B009 - load scipy's own BLAS too, before the limit
    threadpoolctl.threadpool_limits(1, user_api="blas")


def heap_trimmed() -> None:
    """Give the C heap's free pages back to the system (glibc's ``malloc_trim``;
    nothing where there is none).

    Freed numpy arrays below the allocator's mmap threshold stay in the heap,
    counted in the process's memory, until the heap is trimmed: after the
    file's pickup lag (its working arrays, about 110 MB for ten hours) and
    after the analysis (the recording's working memory) they would otherwise
    stay there through the passes and the writing of the outputs.
    """
    try:
        trim = ctypes.CDLL(None).malloc_trim
    except (OSError, AttributeError):
        return
    trim(0)


def machine_mapping(machine) -> dict[str, object] | None:
    """The machine's parameters as a plain mapping (summary, viewer), or None."""
    if machine is None:
        return None
    try:
        return dataclasses.asdict(machine)
    except TypeError:
        return {"repr": repr(machine)}


def _run(stage: declared.Stage, values: dict) -> dict:
    with hooks.stage(stage.name, stage.fn, {k: values[k] for k in stage.inputs}):
        return stage.run(values)


def failed_pass(source: str, window, error: BaseException):
    """A pass whose analysis raised: status ``not_identifiable``, empty numbers, a warning.

    A stage raising is a defect, not a property of the data; the pass is kept
    in the table with the error in words, and the traceback goes to the warnings.
    """
    msg = f"{ANALYSIS_FAILED}: {type(error).__name__}: {error}"
    row: dict[str, object] = {c: math.nan for c in CONTRACT_COLUMNS}
    row.update({"source": source, "pass": window.index, "t_start_s": float(window.t_start_s),
                "t_end_s": float(window.t_end_s), "status": "not_identifiable",
                "message": msg})
    tb = "".join(traceback.format_exception(type(error), error, error.__traceback__))
    warning = f"{source}: pass {window.index}: {msg}\n{tb}"
    return PassResult(source, window.index, "not_identifiable", msg, row,
                      warnings=(warning,)), warning


def analyze_pass(recording, window, readings, pickup_lag, keep_orders: bool, drawing: dict):
    """One pass through :data:`~.declared.PASS_STAGES` and the view, as a worker runs it.

    Returns
    -------
    analysis : PassAnalysis
        Reduced to what the outputs do not draw from its view (its frame-rate
        excitation, orders, chassis motion and indicators dropped unless
        ``keep_orders``).
    view : PassView
    notes : list of str
        The numeric warnings met on the way.
    """
    notes: list[str] = []
    what = (f"{recording.source}: pass {window.index} (t={window.t_start_s:.3f}.."
            f"{window.t_end_s:.3f} s, {recording.iso(window.t_start_s)})")
    values = {"recording": recording, "window": window, "readings": readings,
              "pickup_lag": pickup_lag, "machine": recording.machine}
    try:
        with numeric_warnings(notes.append, what):
            for stage in declared.PASS_STAGES:
                values.update(_run(stage, values))
        pa = PassAnalysis(window, values["result"], values["quality"], values["excitation"],
                          values["orders"] if keep_orders else None, values["chassis"],
                          values["curves"], values["peaks"], values["indicators"],
                          values["sweeps"])
    except Exception as err:  # noqa: BLE001 - one pass must not sink the file
        result, _ = failed_pass(recording.source, window, err)
        pa = PassAnalysis(window, result, excitation=values.get("excitation"))
    out = _run(declared.VIEW_STAGE, {"analysis": pa, "keep_orders": keep_orders,
                                     "drawing": drawing})
    return out["analysis"], out["view"], notes


def _file_stages(values: dict, notes: list[str]) -> None:
    """:data:`~.declared.FILE_STAGES` after the read, each under its numeric warnings."""
    source = values["recording"].source
    for stage in declared.FILE_STAGES[1:]:
        with (numeric_warnings(notes.append, f"{source}: {stage.what}") if stage.what
              else contextlib.nullcontext()):
            values.update(_run(stage, values))
    heap_trimmed()


def iter_passes(values: dict, told: Told, workers: int):
    """Every pass through :func:`analyze_pass`, yielded in pass order as each is
    done: ``(analysis, view)``; its warnings told as it comes.

    The readings are let go pass by pass (``values["readings"]`` is emptied).
    """
    rec, windows = values["recording"], values["windows"]
    jobs = [(rec, w, r, values["pickup_lag"], values["keep_orders"], values["drawing"])
            for w, r in zip(windows, values["readings"], strict=True)]
    values["readings"].clear()  # the jobs hold them now, and let each go once done
    results = pass_pool.map_passes(analyze_pass, jobs, workers, release=True)
    for window in windows:
        pa, view, pass_notes = next(results)
        for text in pass_notes:
            told.note(text, window.index, float(window.t_start_s))
        told.of_pass(window, pa.result.warnings)
        yield pa, view


def reduce(stage: declared.Stage, values: dict, told: Told) -> None:
    """One of :data:`~.declared.REDUCE_STAGES` on ``values``, in place: a
    failure is told and leaves the passes as they were (its other outputs None)."""
    source = values["source"]
    try:
        with numeric_warnings(told.at(None), f"{source}: {stage.what}"):
            out = _run(stage, values)
    except Exception as err:  # noqa: BLE001 - a reduce step is not worth the file
        told.note(f"{source}: {stage.what} failed: {type(err).__name__}: {err}")
        out = {k: None for k in stage.outputs if k != "passes"}
    for text in out.pop("file_notes", None) or ():
        told.note(text)
    for p, texts in zip(values["passes"], out.pop("pass_notes", None) or (), strict=False):
        told.of_pass(p.window, texts)
    values.update(out)


def _drawing(values: dict) -> dict:
    """What each pass's view is drawn with: the animation's rate and the
    spectrograms' columns."""
    total_s = sum(w.duration_s for w in values["windows"])
    view = outputs.pass_view
    return {"rate_hz": view.animation_rate(total_s) if total_s > 0 else view.ANIMATION_RATE_HZ,
            "columns": view.overlay_columns([s for s, _, _ in values["spectra"]
                                             if s is not None])}


def analyze_file(path: str | rotation.Unit, machine_file: str | None = None,
                 keep_orders: bool = False, input_file: str | None = None,
                 map_options: dict | None = None, pass_workers: int = 1) -> FileResult:
    """Run the declared chain on one recording: an input file, or a logger's rotated files.

    Parameters
    ----------
    path : str or Unit
        A ``*.mcap`` or ``*.csv`` log, or the files of one recording
        (:class:`pipeline.rotation.Unit`: a logger's rotated files, joined
        before the passes are found).
    machine_file : str or None
        ``--machine FILE`` (or ``paper``); wins over the file beside the log
        and the log's metadata.
    keep_orders : bool
        Keep each pass's excitation, order amplitudes, chassis motion and
        indicators in its :class:`PassAnalysis` (dropped by default to bound
        memory; the outputs draw the pass's view).
    input_file : str or None
        ``--input FILE``: the input mapping for logs not written to the contract.
    map_options : dict or None
        ``cell_m``, ``target_k1_n_per_m``, ``target_passes`` for the map of a
        log with position (:func:`pipeline.maps.build_lot_map`).
    pass_workers : int
        Local processes sharing the passes (:mod:`pipeline.pass_pool`); the
        results do not depend on it.

    Returns
    -------
    FileResult
        ``status == "read"`` with every pass (each with a status), or
        ``"failed"`` with the reason when the input cannot be read. Never raises
        for a bad input; an unexpected exception is reported with its type.
    """
    unit = path if isinstance(path, rotation.Unit) else rotation.Unit((path,), ("",))
    notes: list[str] = []  # the numeric warnings of the stages, in words
    values = {"unit": unit, "machine_file": machine_file, "input_file": input_file,
              "notes": notes, "workers": pass_workers, "names": None,
              "keep_orders": keep_orders, "map_options": map_options}
    values.update(_run(declared.FILE_STAGES[0], values))
    if values["failure"] is not None:
        return dataclasses.replace(values["failure"], files=values["files"], apart=unit.apart)
    single_threaded_blas()
    try:
        _file_stages(values, notes)
    except Exception as err:  # noqa: BLE001 - a defect in a file-wide stage
        return _file_wide_failure(unit.path, values["recording"], err, notes)
    fr = _analysed(unit.path, values, notes, pass_workers)
    fr = dataclasses.replace(fr, files=values["files"], apart=unit.apart)
    values.clear()  # the recording's memory freed before the outputs are written
    heap_trimmed()
    return fr


def _analysed(path: str, values: dict, notes: list[str], workers: int) -> FileResult:
    """The per-pass and reduce stages of a read recording whose passes were found."""
    rec = values["recording"]
    told = Told(rec.source, rec.warnings)
    for text in notes:
        told.note(text)
    if not values["windows"]:
        told.note(no_pass_note(rec))
    values["drawing"] = _drawing(values)
    passes, views = [], []
    for pa, view in iter_passes(values, told, workers):
        passes.append(pa)
        views.append(view)
    values.update(passes=passes, machine=rec.machine, source=rec.source, noted=told.at)
    for stage in declared.REDUCE_STAGES:
        reduce(stage, values, told)
    lag = values["pickup_lag"]
    return FileResult(
        source=rec.source, path=path, sha256=rec.sha256, status=STATUS_READ,
        format=rec.format, t0_ns=int(rec.t0_ns), duration_s=float(rec.t_end_s),
        machine=machine_mapping(rec.machine), machine_source=rec.machine_source,
        pickup_lag_s=None if lag is None else _finite(lag.lag_s),
        pickup_lag_std_s=None if lag is None else _finite(lag.lag_std_s),
        passes=tuple(values["passes"]), diagnostics=tuple(told.diagnostics),
        traces=values["traces"], spectrograms=values["spectrograms"] or (),
        compaction=values["compaction"], processing=tuple(rec.processing),
        lot_map=values["lot_map"], views=tuple(views))


def _file_wide_failure(path: str, rec, err: Exception, notes: list[str]) -> FileResult:
    """A read log whose file-wide stage (pass finding, excitation tracking) raised."""
    told = Told(rec.source, rec.warnings)
    for text in notes:
        told.note(text)
    return dataclasses.replace(
        steps_file.failed_file(path, rec.sha256,
                               f"{ANALYSIS_FAILED}: {type(err).__name__}: {err}"),
        source=rec.source, format=rec.format, machine_source=rec.machine_source,
        machine=machine_mapping(rec.machine), diagnostics=tuple(told.diagnostics))


#: The shortest log that can hold a pass (s): a run-up and a run-down of a
#: second or more each around a few seconds of steady operation.
MIN_PASS_LOG_S = 10.0


def no_pass_note(rec) -> str:
    """Why a read log has no pass, in words."""
    dur = float(rec.t_end_s)
    if dur < MIN_PASS_LOG_S:
        return (f"{rec.source}: only {dur:.2f} s of data: too short to hold a pass (a run-up, "
                f"steady operation and a run-down need {MIN_PASS_LOG_S:.0f} s or more); no k1")
    return (f"{rec.source}: no pass found in {dur:.1f} s of data: no pass markers, and neither "
            "the speed pickup nor the drum's vibration shows the vibrator running")


def _finite(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None

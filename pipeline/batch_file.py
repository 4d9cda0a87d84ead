"""The per-file task: one input through the whole chain.

:func:`analyze_file` reads one log, finds its passes, tracks the excitation
and runs every pass through the per-pass stages, in this process or shared
among local processes (:mod:`pipeline.pass_pool`), then the file-level
stages (the stiffness tracks on the file's basis, the spectrograms, the
compaction curve, the map). It returns a picklable
:class:`~pipeline.outputs.file_result.FileResult`, never raises for a bad
input (status ``failed`` with the reason), and a stage failing on one pass
never sinks the file. The per-pass work units (``_pass_job`` and its kin) are
module-level functions, so that a forked worker finds them.
"""

from __future__ import annotations

import dataclasses
import math
import traceback
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from . import discovery, pass_pool
from .errors import PipelineError
from .numeric import numeric_warnings

if TYPE_CHECKING:  # the stages load when a file reaches them, not at start-up
    from .outputs.file_result import FileResult, Issue

ANALYSIS_FAILED = "analysis failed"


_BLAS_PINNED = False


def single_threaded_blas() -> None:
    """Run BLAS on one thread in this process, once.

    Multi-threaded BLAS sums in an order that depends on the thread count, so
    the last bits of a fit would differ between this process and a Dask worker
    (whose nanny starts it with ``OPENBLAS_NUM_THREADS=1``); and on the fits'
    tiny matrices extra threads only spin. Files, not BLAS calls, are the unit
    of parallel work here.
    """
    global _BLAS_PINNED
    if _BLAS_PINNED:
        return
    _BLAS_PINNED = True
    import scipy.linalg  # noqa: F401 - load scipy's own BLAS too
    from threadpoolctl import threadpool_limits

    threadpool_limits(1, user_api="blas")


def _failed(path: str, sha256: str, reason: str) -> FileResult:
    from .outputs.file_result import STATUS_FAILED, FileResult

    return FileResult(source=Path(path).name, path=path, sha256=sha256, status=STATUS_FAILED,
                      reason=reason)


def _sha_or_empty(path: str) -> str:
    from .io.atomic import file_sha256

    try:
        return file_sha256(path)
    except OSError:
        return ""


def failed_pass(source: str, window, error: BaseException):
    """A pass whose analysis raised: status ``not_identifiable``, empty numbers, a warning.

    A stage raising is a defect, not a property of the data; the pass is kept
    in the table with the error in words, and the traceback goes to the warnings.
    """
    from .fit.types import CONTRACT_COLUMNS, PassResult

    msg = f"{ANALYSIS_FAILED}: {type(error).__name__}: {error}"
    row: dict[str, object] = {c: math.nan for c in CONTRACT_COLUMNS}
    row.update({"source": source, "pass": window.index, "t_start_s": float(window.t_start_s),
                "t_end_s": float(window.t_end_s), "status": "not_identifiable",
                "message": msg})
    tb = "".join(traceback.format_exception(type(error), error, error.__traceback__))
    warning = f"{source}: pass {window.index}: {msg}\n{tb}"
    return PassResult(source, window.index, "not_identifiable", msg, row,
                      warnings=(warning,)), warning


def _machine_mapping(machine) -> dict[str, object] | None:
    if machine is None:
        return None
    try:
        return dataclasses.asdict(machine)
    except TypeError:
        return {"repr": repr(machine)}


def _analyze_pass(rec, window, excitation, machine, keep_orders: bool = False):
    """One pass through the per-pass stages (any of them may raise). The order
    amplitudes (1.2 MB per minute of pass; 0.7 GB for a 10-hour log) are dropped
    unless ``keep_orders``: the outputs draw the chassis motion and indicators
    made from them."""
    from . import fit, segment, spectral, tracking
    from .outputs.file_result import PassAnalysis

    quality = segment.pass_quality(rec, window)
    orders = tracking.order_amplitudes(rec, window, excitation)
    chassis = tracking.chassis_motion(orders, excitation, machine)
    curves = tuple(spectral.response_curves(window, excitation, chassis))
    peaks = tuple(pk for c in curves for pk in spectral.find_peaks(c))
    indic = spectral.indicators(orders, excitation, window, machine)
    result = fit.fit_pass(rec, window, quality, excitation, orders, chassis, indic, list(curves))
    return PassAnalysis(window, result, quality, excitation, orders if keep_orders else None,
                        chassis, curves, peaks, indic)


def _call(fn, *args):
    return fn(*args)


def _spectrogram_job(rec, name: str):
    """A channel's spectrogram for the viewer, the numeric warnings met, and
    the failure in words (None when it was made)."""
    from . import spectral
    from .outputs.viewer_data import MAX_IMAGE_COLUMNS

    notes: list[str] = []
    try:
        # no more frames than the viewer's image has columns: bounded memory
        with numeric_warnings(notes.append, f"{rec.source}: {name}: spectrogram"):
            spec = spectral.spectrogram(rec.channels[name], max_frames=MAX_IMAGE_COLUMNS)
    except Exception as err:  # noqa: BLE001 - the viewer picture is not worth the file
        return None, notes, f"{rec.source}: {name}: spectrogram failed: {type(err).__name__}: {err}"
    return spec, notes, None


def _readings_job(rec, window):
    """The tracker's readings of one pass, and the warnings met on the way
    (message, category, file, line), for the caller to raise again."""
    from . import tracking

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = tracking.pass_readings(rec, window)
    return r, [(w.message, w.category, w.filename, w.lineno) for w in caught]


def _readings_and_spectrograms(rec, windows, names: list[str], workers: int):
    """The tracker's readings of every pass, and the spectrograms of the
    channels ``names`` (:func:`_spectrogram_job`), in one pool.

    The spectrograms come first, while the recording is all that is held:
    their working memory then adds to it alone, not to every pass's analysis
    as well. The readings' warnings are told here, as if met here.
    """
    jobs = [(_spectrogram_job, rec, name) for name in names]
    jobs += [(_readings_job, rec, w) for w in windows]
    results = pass_pool.map_passes(_call, jobs, workers, release=True)
    spectra = [next(results) for _ in names]
    readings = []
    for r, caught in results:
        readings.append(r)
        for w in caught:  # as if met here (the caller's numeric_warnings)
            warnings.warn_explicit(*w)
    return readings, spectra


def _pass_job(rec, window, readings, shared, rate_hz: float, keep_orders: bool):
    """One pass, as a worker runs it: the excitation tracker's filter on the
    pass's readings and the file's lag, the pass's analysis reduced to what
    the outputs draw (:func:`pipeline.outputs.viewer_data.slim_pass`, the
    animation at ``rate_hz``), its view, and the numeric warnings met on the way."""
    from . import tracking
    from .outputs.file_result import PassAnalysis
    from .outputs.viewer_data import slim_pass

    notes: list[str] = []
    what = (f"{rec.source}: pass {window.index} (t={window.t_start_s:.3f}.."
            f"{window.t_end_s:.3f} s, {rec.iso(window.t_start_s)})")
    excitation = None
    try:
        with numeric_warnings(notes.append, what):
            excitation = tracking.track_pass(rec, window, readings, shared)
            pa = _analyze_pass(rec, window, excitation, rec.machine, keep_orders)
    except Exception as err:  # noqa: BLE001 - one pass must not sink the file
        result, _ = failed_pass(rec.source, window, err)
        pa = PassAnalysis(window, result, excitation=excitation)
    pa, view = slim_pass(pa, rate_hz, keep=keep_orders)
    return pa, view, notes


def _complete_tracks(passes, machine, note, source: str):
    """The stiffness tracks of passes without a sweep fit of their own, on the
    file's other passes (:func:`pipeline.fit.complete_tracks`)."""
    from . import fit

    try:
        with numeric_warnings(note, f"{source}: stiffness tracks"):
            done = fit.complete_tracks([p.result for p in passes], machine,
                                       [p.window.run_up is None and p.window.run_down is None
                                        for p in passes])
    except Exception as err:  # noqa: BLE001 - the tracks are not worth the file
        note(f"{source}: stiffness tracks failed: {type(err).__name__}: {err}")
        return passes
    return [dataclasses.replace(p, result=r) for p, r in zip(passes, done, strict=True)]


def _issues(rec) -> list[Issue]:
    from .outputs.file_result import Issue

    return [Issue(w.t_s, "WARN", str(w)) for w in rec.warnings]


def _lot_map(rec, passes, map_options: dict | None, noted) -> object | None:
    """The map of a log with position (None without); the map stage is imported
    only for such a log."""
    if rec.gnss is None:
        return None
    from .batch_map import lot_map

    return lot_map(rec, passes, map_options, noted)


def analyze_file(path: str, machine_file: str | None = None,
                 keep_orders: bool = False, input_file: str | None = None,
                 map_options: dict | None = None, pass_workers: int = 1) -> FileResult:
    """Run the pipeline on one input file.

    Parameters
    ----------
    path : str
        A ``*.mcap`` or ``*.csv`` log.
    machine_file : str or None
        ``--machine FILE`` (or ``paper``); wins over the file beside the log
        and the log's metadata.
    keep_orders : bool
        Keep each pass's order amplitudes, chassis motion and indicators in
        its :class:`PassAnalysis` (dropped by default to bound memory; the
        recording draws the pass's view,
        :class:`~pipeline.outputs.viewer_data.PassView`).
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
    # reading first: the readers need numpy and the machine only, and the
    # stages' imports (scipy, filterpy, matplotlib) need not delay it
    from . import io
    from .model import MachineError

    why = discovery.not_regular(path)
    if why is not None:  # never opened: a named pipe would block the run
        return _failed(path, "", f"{Path(path).name}: {why}")
    notes: list[str] = []  # the numeric warnings of the stages, in words
    try:
        with numeric_warnings(notes.append, f"{Path(path).name}: reading"):
            rec = io.read(path, machine_file=machine_file,
                           input_file=input_file)
    except (PipelineError, MachineError) as err:
        return _failed(path, _sha_or_empty(path), str(err))
    except MemoryError:
        return _failed(path, _sha_or_empty(path), "out of memory while reading")
    except Exception as err:  # noqa: BLE001 - last resort: one input must not stop the batch
        return _failed(path, _sha_or_empty(path),
                       f"unexpected {type(err).__name__} while reading: {err}")
    from . import fit, segment, tracking
    from .outputs.file_result import STATUS_READ, FileResult, Issue, PassAnalysis, Trace
    from .outputs.viewer_data import (
        ANIMATION_RATE_HZ,
        VIEWS_KEY,
        animation_rate,
        channel_trace,
        speed_trace,
    )

    single_threaded_blas()
    source = rec.source
    # the viewer's traces first, while the recording is all that is held
    traces: list[Trace] = [channel_trace(rec.channels[n]) for n in sorted(rec.channels)]
    if rec.speed is not None:
        traces.append(speed_trace(rec.speed))
    names = sorted(rec.channels)
    try:
        with numeric_warnings(notes.append, f"{source}: pass finding and excitation tracking"):
            windows = list(segment.split_passes(rec))
            # the tracker's per-pass readings, then the file's pickup lag; each
            # pass's filter runs with the rest of its analysis (_pass_job)
            readings, spectra = _readings_and_spectrograms(rec, windows, names, pass_workers)
            shared = tracking.file_lag(readings) if windows else None
    except Exception as err:  # noqa: BLE001 - a defect in a file-wide stage
        return dataclasses.replace(
            _failed(path, rec.sha256, f"{ANALYSIS_FAILED}: {type(err).__name__}: {err}"),
            source=source, format=rec.format, machine_source=rec.machine_source,
            machine=_machine_mapping(rec.machine),
            warnings=tuple(str(w) for w in rec.warnings) + tuple(notes))
    passes: list[PassAnalysis] = []
    pass_warnings: list[str] = []
    issues = _issues(rec)

    def noted(t_s: float | None):
        def note(text: str) -> None:
            pass_warnings.append(text)
            issues.append(Issue(t_s, "WARN", text))
        return note

    for w in notes:
        noted(None)(w)
    # each pass reduced to what the outputs draw once analysed (in its worker):
    # its frame-rate chassis motion and indicators would grow with the log
    views = []
    total_s = sum(w.duration_s for w in windows)
    rate = animation_rate(total_s) if total_s > 0 else ANIMATION_RATE_HZ
    # the passes in one pool (the spectrograms were made with the readings)
    jobs = [(rec, window, r, shared, rate, keep_orders)
            for window, r in zip(windows, readings, strict=True)]
    del readings  # the jobs hold them now, and let each go once its pass is done
    results = pass_pool.map_passes(_pass_job, jobs, pass_workers, release=True)
    for window in windows:
        pa, view, pass_notes = next(results)
        for text in pass_notes:
            noted(window.t_start_s)(text)
        views.append(view)
        passes.append(pa)
        for w in pa.result.warnings:
            pass_warnings.append(w)
            issues.append(Issue(window.t_start_s, "WARN", w.splitlines()[0]))
    tracked = _complete_tracks(passes, rec.machine, noted(None), source)
    for before, after in zip(passes, tracked, strict=True):
        for w in after.result.warnings[len(before.result.warnings):]:
            pass_warnings.append(w)
            issues.append(Issue(after.window.t_start_s, "WARN", w.splitlines()[0]))
    passes = tracked
    spectrograms = []
    for spec, spec_notes, failure in spectra:  # their notes told here, after the passes'
        for text in spec_notes:
            noted(None)(text)
        if spec is not None:
            spectrograms.append(spec)
        else:
            pass_warnings.append(failure)
            issues.append(Issue(None, "WARN", failure))
    compaction = None
    if passes:
        try:
            with numeric_warnings(noted(None), f"{source}: compaction curve"):
                compaction = fit.compaction_curve([p.result for p in passes])
        except Exception as err:  # noqa: BLE001
            w = f"{source}: compaction curve failed: {type(err).__name__}: {err}"
            pass_warnings.append(w)
            issues.append(Issue(None, "WARN", w))
    lot_map = _lot_map(rec, passes, map_options, noted)
    return FileResult(
        source=source, path=path, sha256=rec.sha256, status=STATUS_READ, format=rec.format,
        t0_ns=int(rec.t0_ns), duration_s=float(rec.t_end_s),
        machine=_machine_mapping(rec.machine), machine_source=rec.machine_source,
        pickup_lag_s=None if shared is None else _finite(shared.lag_s),
        pickup_lag_std_s=None if shared is None else _finite(shared.lag_std_s),
        passes=tuple(passes),
        warnings=tuple(str(w) for w in rec.warnings) + tuple(pass_warnings),
        issues=tuple(issues), traces=tuple(traces), spectrograms=tuple(spectrograms),
        compaction=compaction, processing=tuple(rec.processing), lot_map=lot_map,
        extra={VIEWS_KEY: tuple(views)},
    )


def _finite(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None

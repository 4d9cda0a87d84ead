"""The per-file task: one input through the whole chain.

:func:`analyze_file` reads one log, finds its passes, tracks the excitation
and runs every pass through the per-pass stages, in this process or shared
among local processes (:mod:`pipeline.pass_pool`), then the file-level
stages (the stiffness tracks on the file's basis, the spectrograms, the
compaction curve, the map). It returns a picklable
:class:`~pipeline.results.file.FileResult`, never raises for a bad
input (status ``failed`` with the reason), and a stage failing on one pass
never sinks the file. The per-pass work units are in :mod:`pipeline.batch_pass`.

The stages are imported lazily (:mod:`lazy_loader`): each loads when a file
first reaches it, so reading a log waits for none of scipy, filterpy or
matplotlib.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING

import lazy_loader as lazy

# the stage packages load their names on first use (lazy_loader.attach in
# each); the outputs' modules here load when a file first reaches them
from . import batch_unit, discovery, fit, io, pass_pool, rotation, segment, tracking
from .batch_pass import (  # noqa: F401 - failed_pass re-exported
    ANALYSIS_FAILED,
    failed_pass,
    pass_job,
    readings_and_spectrograms,
)
from .errors import PipelineError
from .io.atomic import file_sha256
from .model import MachineError
from .numeric import numeric_warnings

if TYPE_CHECKING:
    from .outputs.file_result import FileResult, Issue
    from .recording import Recording

batch_map = lazy.load("pipeline.batch_map", suppress_warning=True)
ctypes = lazy.load("ctypes")
file_result = lazy.load("pipeline.results.file", suppress_warning=True)
pass_view = lazy.load("pipeline.outputs.pass_view", suppress_warning=True)
response_envelopes = lazy.load("pipeline.outputs.response_envelopes", suppress_warning=True)
scipy = lazy.load("scipy")
threadpoolctl = lazy.load("threadpoolctl")
viewer_data = lazy.load("pipeline.outputs.viewer_data", suppress_warning=True)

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
    getattr(scipy, "linalg")  # noqa: B009 - load scipy's own BLAS too, before the limit
    threadpoolctl.threadpool_limits(1, user_api="blas")


def _heap_trimmed() -> None:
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


def _failed(path: str, sha256: str, reason: str) -> FileResult:
    return file_result.FileResult(source=Path(path).name, path=path, sha256=sha256,
                                  status=file_result.STATUS_FAILED, reason=reason)


def _sha_or_empty(path: str) -> str:
    try:
        return file_sha256(path)
    except OSError:
        return ""


def machine_mapping(machine) -> dict[str, object] | None:
    """The machine's parameters as a plain mapping (summary, viewer), or None."""
    if machine is None:
        return None
    try:
        return dataclasses.asdict(machine)
    except TypeError:
        return {"repr": repr(machine)}


class _Warnings:
    """A file's warnings (text, in full) and its text log's lines, in the
    order they are met; the recording's own warnings open the text log."""

    def __init__(self, rec) -> None:
        self.texts: list[str] = []
        self.issues: list[Issue] = [file_result.Issue(w.t_s, "WARN", str(w))
                                    for w in rec.warnings]

    def noted(self, t_s: float | None):
        """The function that notes a warning at ``t_s`` (s; None: file-wide)."""
        def note(text: str) -> None:
            self.texts.append(text)
            self.issues.append(file_result.Issue(t_s, "WARN", text))
        return note

    def of_pass(self, t_s: float, text: str) -> None:
        """A pass result's warning: in full, and its first line in the text log."""
        self.texts.append(text)
        self.issues.append(file_result.Issue(t_s, "WARN", text.splitlines()[0]))


def _read_log(path: str, machine_file, input_file, notes: list[str],
              t_zero_ns: int | None = None):
    """``(recording, None)``, or ``(None, failed result)`` when the log cannot be
    read; ``t_zero_ns``: the start of the recording the file continues."""
    try:
        with numeric_warnings(notes.append, f"{Path(path).name}: reading"):
            return io.read(path, machine_file=machine_file, input_file=input_file,
                           t_zero_ns=t_zero_ns), None
    except (PipelineError, MachineError) as err:
        reason = str(err)
    except MemoryError:
        reason = "out of memory while reading"
    except Exception as err:  # noqa: BLE001 - last resort: one input must not stop the batch
        reason = f"unexpected {type(err).__name__} while reading: {err}"
    return None, _failed(path, _sha_or_empty(path), reason)


def _read_recording(unit, machine_file, input_file, notes: list[str]):
    """``(recording, files, None)`` of a unit of work, or ``(None, files,
    failed result)``; ``files`` is empty for a recording of one file."""
    if len(unit.paths) > 1:
        return batch_unit.read_unit(unit, machine_file, input_file, notes, _read_log)
    why = discovery.not_regular(unit.path)
    if why is not None:  # never opened: a named pipe would block the run
        return None, (), _failed(unit.path, "", f"{Path(unit.path).name}: {why}")
    rec, failure = _read_log(unit.path, machine_file, input_file, notes)
    return rec, (), failure


def _traces(rec) -> list:
    """The viewer's traces of the recording's channels (by name) and its speed pickup."""
    traces = [viewer_data.channel_trace(rec.channels[n]) for n in sorted(rec.channels)]
    if rec.speed is not None:
        traces.append(viewer_data.speed_trace(rec.speed))
    return traces


def _passes_found(rec, pass_workers: int):
    """The passes' windows, the tracker's readings of each, the spectrograms'
    results (:func:`_spectrogram_job`) and the file's pickup lag (None
    without passes)."""
    windows = list(segment.split_passes(rec))
    # the tracker's per-pass readings, then the file's pickup lag; each
    # pass's filter runs with the rest of its analysis (pass_job)
    readings, spectra = readings_and_spectrograms(rec, windows, sorted(rec.channels),
                                                   pass_workers)
    shared = tracking.file_lag(readings) if windows else None
    _heap_trimmed()
    return windows, readings, spectra, shared


def _file_wide_failure(path: str, rec, err: Exception, notes: list[str]) -> FileResult:
    """A read log whose file-wide stage (pass finding, excitation tracking) raised."""
    return dataclasses.replace(
        _failed(path, rec.sha256, f"{ANALYSIS_FAILED}: {type(err).__name__}: {err}"),
        source=rec.source, format=rec.format, machine_source=rec.machine_source,
        machine=machine_mapping(rec.machine),
        warnings=tuple(str(w) for w in rec.warnings) + tuple(notes))


def _analysed_passes(rec, windows, readings, shared, drawing: dict, keep_orders: bool,
                     pass_workers: int, told: _Warnings):
    """Every pass analysed in one pool (:func:`pass_job`), in pass order:
    ``(passes, views)``; their warnings told as they come.

    Each pass comes back reduced to what the outputs draw from it beside its
    view: its frame-rate excitation, chassis motion and indicators would grow
    with the log. The readings are let go pass by pass (the list is emptied).
    """
    total_s = sum(w.duration_s for w in windows)
    rate = (pass_view.animation_rate(total_s) if total_s > 0
            else pass_view.ANIMATION_RATE_HZ)
    drawing = {**drawing, "rate_hz": rate}
    jobs = [(rec, window, r, shared, keep_orders, drawing)
            for window, r in zip(windows, readings, strict=True)]
    readings.clear()  # the jobs hold them now, and let each go once its pass is done
    results = pass_pool.map_passes(pass_job, jobs, pass_workers, release=True)
    passes, views = [], []
    for window in windows:
        pa, view, pass_notes = next(results)
        for text in pass_notes:
            told.noted(window.t_start_s)(text)
        views.append(view)
        passes.append(pa)
        for w in pa.result.warnings:
            told.of_pass(window.t_start_s, w)
    return passes, views


def _complete_tracks(passes, machine, told: _Warnings, source: str):
    """The stiffness tracks of passes without a sweep fit of their own, on the
    file's other passes (:func:`pipeline.fit.complete_tracks`); the warnings
    it adds to a pass told.

    It changes the ``k1`` of passes without a sweep, whose views (made
    before) have no sweep envelopes to redraw, and of sweep passes whose law
    the phase pulse decided (:func:`pipeline.fit.law_pass.with_pulse_law`):
    their views keep the viscous fit's envelope, the fit the sweeps made.
    """
    try:
        with numeric_warnings(told.noted(None), f"{source}: stiffness tracks"):
            done, file_notes = fit.complete_tracks(
                [p.result for p in passes], machine,
                [p.window.run_up is None and p.window.run_down is None for p in passes])
    except Exception as err:  # noqa: BLE001 - the tracks are not worth the file
        told.noted(None)(f"{source}: stiffness tracks failed: {type(err).__name__}: {err}")
        return passes
    for text in file_notes:
        told.noted(None)(text)
    tracked = [dataclasses.replace(p, result=r) for p, r in zip(passes, done, strict=True)]
    for before, after in zip(passes, tracked, strict=True):
        for w in after.result.warnings[len(before.result.warnings):]:
            told.of_pass(after.window.t_start_s, w)
    return tracked


def _spectrograms(spectra, told: _Warnings) -> list:
    """The spectrograms made; their notes and failures told (after the passes')."""
    out = []
    for spec, spec_notes, failure in spectra:
        for text in spec_notes:
            told.noted(None)(text)
        if spec is not None:
            out.append(spec)
        else:
            told.noted(None)(failure)
    return out


def _compaction(passes, told: _Warnings, source: str):
    """The file's compaction curve (None without passes, or when it fails)."""
    if not passes:
        return None
    try:
        with numeric_warnings(told.noted(None), f"{source}: compaction curve"):
            return fit.compaction_curve([p.result for p in passes])
    except Exception as err:  # noqa: BLE001
        told.noted(None)(f"{source}: compaction curve failed: {type(err).__name__}: {err}")
        return None


def _amplitude_dependence(passes, told: _Warnings, source: str) -> None:
    """The soil's amplitude dependence where the file ran two settings
    (:func:`pipeline.fit.amplitude_dependence`), told as a file warning."""
    try:
        with numeric_warnings(told.noted(None), f"{source}: amplitude dependence"):
            found = fit.amplitude_dependence([p.result for p in passes])
    except Exception as err:  # noqa: BLE001 - a figure beside the passes
        told.noted(None)(f"{source}: amplitude dependence failed: {type(err).__name__}: {err}")
        return
    for dep in found:
        told.noted(None)(dep.text(source))


def _lot_map(rec, passes, map_options: dict | None, noted) -> object | None:
    """The map of a log with position (None without); the map stage is loaded
    only for such a log."""
    if rec.gnss is None:
        return None
    return batch_map.lot_map(rec, passes, map_options, noted)


def analyze_file(path: str | rotation.Unit, machine_file: str | None = None,
                 keep_orders: bool = False, input_file: str | None = None,
                 map_options: dict | None = None, pass_workers: int = 1) -> FileResult:
    """Run the pipeline on one recording: an input file, or a logger's rotated files.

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
        memory; the outputs draw the pass's view,
        :class:`~pipeline.outputs.pass_view.PassView`).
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
    path = unit.path
    notes: list[str] = []  # the numeric warnings of the stages, in words
    rec, files, failure = _read_recording(unit, machine_file, input_file, notes)
    if failure is not None:
        return dataclasses.replace(failure, files=files, apart=unit.apart)
    single_threaded_blas()
    # the viewer's traces first, while the recording is all that is held
    traces = _traces(rec)
    try:
        with numeric_warnings(notes.append, f"{rec.source}: pass finding and excitation tracking"):
            windows, readings, spectra, shared = _passes_found(rec, pass_workers)
    except Exception as err:  # noqa: BLE001 - a defect in a file-wide stage
        return _file_wide_failure(path, rec, err, notes)
    fr = _file_analysed(path, rec, traces, windows, readings, spectra, shared, notes,
                        keep_orders, map_options, pass_workers)
    fr = dataclasses.replace(fr, files=files, apart=unit.apart)
    del rec, windows, spectra  # the recording's memory freed before the outputs are written
    _heap_trimmed()
    return fr


def _file_analysed(path: str, rec: Recording, traces, windows, readings, spectra, shared,
                   notes: list[str], keep_orders: bool, map_options: dict | None,
                   pass_workers: int) -> FileResult:
    """The per-pass and file-level stages of a read log whose passes were found."""
    told = _Warnings(rec)
    for w in notes:
        told.noted(None)(w)
    if not windows:
        told.noted(None)(_no_pass_note(rec))
    machine = machine_mapping(rec.machine)
    drawing = {"columns": pass_view.overlay_columns([s for s, _, _ in spectra if s is not None]),
               "machine": machine, "samples": response_envelopes.drum_samples(
                   next((t for t in traces if t.name == "drum_accel"), None))}
    passes, views = _analysed_passes(rec, windows, readings, shared, drawing, keep_orders,
                                     pass_workers, told)
    passes = _complete_tracks(passes, rec.machine, told, rec.source)
    spectrograms = _spectrograms(spectra, told)
    compaction = _compaction(passes, told, rec.source)
    _amplitude_dependence(passes, told, rec.source)
    lot_map = _lot_map(rec, passes, map_options, told.noted)
    return file_result.FileResult(
        source=rec.source, path=path, sha256=rec.sha256, status=file_result.STATUS_READ,
        format=rec.format, t0_ns=int(rec.t0_ns), duration_s=float(rec.t_end_s),
        machine=machine, machine_source=rec.machine_source,
        pickup_lag_s=None if shared is None else _finite(shared.lag_s),
        pickup_lag_std_s=None if shared is None else _finite(shared.lag_std_s),
        passes=tuple(passes),
        warnings=tuple(str(w) for w in rec.warnings) + tuple(told.texts),
        issues=tuple(told.issues), traces=tuple(traces), spectrograms=tuple(spectrograms),
        compaction=compaction, processing=tuple(rec.processing), lot_map=lot_map,
        views=tuple(views),
    )


#: The shortest log that can hold a pass (s): a run-up and a run-down of a
#: second or more each around a few seconds of steady operation.
MIN_PASS_LOG_S = 10.0


def _no_pass_note(rec) -> str:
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

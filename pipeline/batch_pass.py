"""The per-pass work units of the per-file task (:mod:`pipeline.batch_file`).

Module-level functions, so that a forked worker (:mod:`pipeline.pass_pool`)
finds them: the tracker's readings of a pass and a channel's spectrogram
(before the file's pickup lag), then a pass through every per-pass stage
(:func:`pass_job`), reduced to what the outputs draw. The stages are
loaded lazily (:mod:`lazy_loader`), as in :mod:`pipeline.batch_file`.
"""

from __future__ import annotations

import math
import traceback
import warnings

import lazy_loader as lazy

# the stage packages load their names on first use (lazy_loader.attach in each)
from . import fit, pass_pool, segment, spectral, tracking
from .numeric import numeric_warnings

file_result = lazy.load("pipeline.results.file", suppress_warning=True)
pass_view = lazy.load("pipeline.outputs.pass_view", suppress_warning=True)
viewer_data = lazy.load("pipeline.outputs.viewer_data", suppress_warning=True)

ANALYSIS_FAILED = "analysis failed"


def failed_pass(source: str, window, error: BaseException):
    """A pass whose analysis raised: status ``not_identifiable``, empty numbers, a warning.

    A stage raising is a defect, not a property of the data; the pass is kept
    in the table with the error in words, and the traceback goes to the warnings.
    """
    msg = f"{ANALYSIS_FAILED}: {type(error).__name__}: {error}"
    row: dict[str, object] = {c: math.nan for c in fit.CONTRACT_COLUMNS}
    row.update({"source": source, "pass": window.index, "t_start_s": float(window.t_start_s),
                "t_end_s": float(window.t_end_s), "status": "not_identifiable",
                "message": msg})
    tb = "".join(traceback.format_exception(type(error), error, error.__traceback__))
    warning = f"{source}: pass {window.index}: {msg}\n{tb}"
    return fit.PassResult(source, window.index, "not_identifiable", msg, row,
                          warnings=(warning,)), warning


def _analyze_pass(rec, window, excitation, machine, keep_orders: bool = False):
    """One pass through the per-pass stages (any of them may raise). The order
    amplitudes (1.2 MB per minute of pass; 0.7 GB for a 10-hour log) are dropped
    unless ``keep_orders``: the outputs draw the chassis motion and indicators
    made from them."""
    quality = segment.pass_quality(rec, window)
    # the accelerations themselves, where the machine declares its sensors' response
    orders = tracking.sensor_corrected(tracking.order_amplitudes(rec, window, excitation),
                                       excitation, machine)
    chassis = tracking.chassis_motion(orders, excitation, machine)
    curves = tuple(spectral.response_curves(window, excitation, chassis))
    peaks = tuple(pk for c in curves for pk in spectral.find_peaks(c))
    indic = spectral.indicators(orders, excitation, window, machine)
    result = fit.fit_pass(rec, window, quality, excitation, orders, chassis, indic, list(curves))
    return file_result.PassAnalysis(window, result, quality, excitation,
                                    orders if keep_orders else None, chassis, curves, peaks,
                                    indic)


def _call(fn, *args):
    return fn(*args)


def _spectrogram_job(rec, name: str):
    """A channel's spectrogram for the viewer, the numeric warnings met, and
    the failure in words (None when it was made)."""
    notes: list[str] = []
    try:
        # no more frames than the viewer's image has columns: bounded memory
        with numeric_warnings(notes.append, f"{rec.source}: {name}: spectrogram"):
            spec = spectral.spectrogram(rec.channels[name],
                                        max_frames=viewer_data.MAX_IMAGE_COLUMNS)
    except Exception as err:  # noqa: BLE001 - the viewer picture is not worth the file
        return None, notes, f"{rec.source}: {name}: spectrogram failed: {type(err).__name__}: {err}"
    return spec, notes, None


def _readings_job(rec, window):
    """The tracker's readings of one pass, and the warnings met on the way
    (message, category, file, line), for the caller to raise again."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = tracking.pass_readings(rec, window)
    return r, [(w.message, w.category, w.filename, w.lineno) for w in caught]


def readings_and_spectrograms(rec, windows, names: list[str], workers: int):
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


def pass_job(rec, window, readings, shared, keep_orders: bool, drawing: dict):
    """One pass, as a worker runs it: the excitation tracker's filter on the
    pass's readings and the file's lag, the pass's analysis reduced to what
    the outputs do not draw from its view
    (:func:`pipeline.outputs.pass_view.slim_pass`, with ``drawing``: the
    animation's rate, the spectrograms' columns, the machine and the raw drum
    samples), its view, and the numeric warnings met on the way."""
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
        pa = file_result.PassAnalysis(window, result, excitation=excitation)
    pa, view = pass_view.slim_pass(pa, keep=keep_orders, **drawing)
    return pa, view, notes

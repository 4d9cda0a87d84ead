"""The per-pass stages of the chain (:data:`pipeline.chain.declared.PASS_STAGES`).

Each is a pure function of named values of one pass (the recording, its
window, the tracker's readings and the file's pickup lag, then what the
earlier stages made), returning the stage's result. They are module-level,
so that a forked worker (:mod:`pipeline.pass_pool`) finds them. The stage
packages load their names on first use (``lazy_loader.attach_stub`` in each).
"""

from __future__ import annotations

import warnings

# the outputs' drawing helpers load when a pass first reaches them
# (``outputs.pass_view`` at the call)
from .. import fit, hooks, outputs, pass_pool, segment, spectral, tracking
from ..numeric import numeric_warnings


def excitation(recording, window, readings, pickup_lag):
    """The excitation tracker's filter on the pass's readings and the file's lag."""
    return tracking.track_pass(recording, window, readings, pickup_lag)


def quality(recording, window):
    """How good the pass window's data are."""
    return segment.pass_quality(recording, window)


def orders(recording, window, excitation, machine):
    """The order amplitudes, corrected for the sensors' declared response."""
    return tracking.sensor_corrected(tracking.order_amplitudes(recording, window, excitation),
                                     excitation, machine)


def chassis(orders, excitation, machine):
    """The drum's and the chassis's motion from the order amplitudes."""
    return tracking.chassis_motion(orders, excitation, machine)


def curves(window, excitation, chassis):
    """The pass's response curves (amplitude against speed)."""
    return tuple(spectral.response_curves(window, excitation, chassis))


def peaks(curves):
    """The resonance peaks of every response curve."""
    return tuple(pk for c in curves for pk in spectral.find_peaks(c))


def indicators(orders, excitation, window, machine):
    """The 1-DOF compaction indicators (CMV, RMV, CCV, lift-off)."""
    return spectral.indicators(orders, excitation, window, machine)


def k1_fit(recording, window, quality, excitation, orders, chassis, indicators, curves, peaks):
    """The pass's ``k1``, its interval and status (:func:`pipeline.fit.fit_pass`),
    its first guess from the peaks stage's resonance peaks."""
    return fit.fit_pass(recording, window, quality, excitation, orders, chassis, indicators,
                        list(curves), peaks)


def view(analysis, keep_orders, drawing):
    """The pass reduced to what the outputs draw beside its view, and its view
    (:func:`pipeline.outputs.pass_view.slim_pass`, with ``drawing``: the
    animation's rate and the spectrograms' columns)."""
    return outputs.pass_view.slim_pass(analysis, keep=keep_orders, **drawing)


def envelopes(recording, window, excitation, curves, result):
    """The fit's measured and simulated sweep envelopes, at its parameters
    (:func:`pipeline.fit.compared_envelopes`), for the outputs to draw."""
    return fit.compared_envelopes(recording, window, excitation, curves, result)


def _spectrogram(recording, name: str):
    """A channel's spectrogram for the viewer, the numeric warnings met, and
    the failure in words (None when it was made)."""
    notes: list[str] = []
    try:
        # no more frames than the viewer's image has columns: bounded memory
        with (numeric_warnings(notes.append, f"{recording.source}: {name}: spectrogram"),
              hooks.stage("spectrogram")):
            spec = spectral.spectrogram(recording.channels[name],
                                        max_frames=outputs.viewer_data.MAX_IMAGE_COLUMNS)
    except Exception as err:  # noqa: BLE001 - the viewer picture is not worth the file
        return None, notes, (f"{recording.source}: {name}: spectrogram failed: "
                             f"{type(err).__name__}: {err}")
    return spec, notes, None


def _readings(recording, window):
    """The tracker's readings of one pass, and the warnings met on the way
    (message, category, file, line), for the caller to raise again."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = tracking.pass_readings(recording, window)
    return r, [(w.message, w.category, w.filename, w.lineno) for w in caught]


def _call(fn, *args):
    return fn(*args)


def readings_and_spectrograms(recording, windows, workers: int, names=None):
    """The tracker's readings of every pass, and the spectrograms of the
    channels ``names`` (default: every channel, by name), in one pool.

    The spectrograms come first, while the recording is all that is held:
    their working memory then adds to it alone, not to every pass's analysis
    as well. The readings' warnings are told here, as if met here.

    Returns
    -------
    readings : list
        One per window.
    spectra : list of (Spectrogram or None, notes, failure)
        One per channel named.
    """
    names = sorted(recording.channels) if names is None else list(names)
    jobs = [(_spectrogram, recording, name) for name in names]
    jobs += [(_readings, recording, w) for w in windows]
    results = pass_pool.map_passes(_call, jobs, workers, release=True)
    spectra = [next(results) for _ in names]
    readings = []
    for r, caught in results:
        readings.append(r)
        for w in caught:  # as if met here (the caller's numeric_warnings)
            warnings.warn_explicit(*w)
    return readings, spectra

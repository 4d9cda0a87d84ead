"""The stiffness track of the pass still being driven, before it ends.

While a pass is open (its end marker not yet in the file), its steady part so
far is tracked on the data flushed so far: the pass's readings and excitation
(:func:`pipeline.tracking.track_pass`, with the pickup lag of the passes seen
and its own), its order amplitudes and lift-off frames, the track's points
(:func:`pipeline.fit.track_points.track_points`), and ``k1`` at each point
(:func:`pipeline.fit.track.stiffness_track`) on the basis of the passes of
the recording already finished: ``c1``, the amplitude scale and the pulse
delay their sweeps measured (:func:`pipeline.fit.track_file.open_pass_basis`),
or the prior before any.

The points are provisional twice over: the pass's own sweep (its run-down,
still to come) may give it a basis of its own, and the excitation's smoother
sees only the data so far. When the pass closes, its track in ``k1_track.*``
replaces them (:mod:`pipeline.live.state`).

A setting of the amplitude logged or declared for the pass is applied as the
offline fit applies it; an amplitude step the data alone show (no setting
logged) is found only once the pass is fitted.
"""

from __future__ import annotations

import dataclasses

# the fit's and the indicators' modules load with the first open pass tracked
# (``fit.track``, ``spectral.judged_indicators`` at the call)
from .. import fit, spectral, tracking
from ..numeric import numeric_warnings


@dataclasses.dataclass(frozen=True)
class OpenTrack:
    """The provisional track of one open pass.

    Attributes
    ----------
    pass_no : int
        The pass's index in its file.
    track : pipeline.results.fit.StiffnessTrack
        Its points so far, ``basis`` naming where ``c1`` and the scale came
        from (``file``: the finished passes; ``prior`` or ``declared``).
    """

    pass_no: int
    track: object


def basis_results(finished: list, earlier: list) -> list:
    """The pass results the open pass's basis rests on: the file's finished
    passes, or, before the file has one, those of the file before it in the
    same folder (the logger rotated within the recording)."""
    return list(finished) if finished else list(earlier)


def _setting(rec, window, pts, machine):
    """The pass's machine and points at its logged or declared amplitude setting."""
    setting = fit.amplitude.pass_setting(machine, rec.amplitude, window)
    if setting is None:
        return machine, pts
    return (fit.amplitude.pass_machine(machine, setting),
            fit.amplitude.setting_track_points(pts, setting, machine))


def _points(rec, window, readings, shared, machine):
    """The track points of ``window``'s steady part so far, or None."""
    excitation = tracking.track_pass(rec, window, readings, shared)
    orders = tracking.sensor_corrected(tracking.order_amplitudes(rec, window, excitation),
                                       excitation, machine)
    indic = None
    if orders is not None:
        orders, indic = spectral.judged_indicators(
            orders, excitation, window, machine, rec.channels.get("drum_accel"))
    return fit.track_points.track_points(orders, excitation, window.steady, indic)


def open_track(rec, window, readings_seen: list, shared, results: list,
               notes: list[str]) -> OpenTrack | None:
    """The provisional stiffness track of the open pass ``window``.

    Parameters
    ----------
    rec : pipeline.recording.Recording
        The file as far as it is flushed.
    window : pipeline.recording.PassWindow
        The open pass (``incomplete``), as the segmenter finds it so far.
    readings_seen : list of PassReadings
        The excitation tracker's readings of the file's finished passes.
    shared : pipeline.tracking.FileLag or None
        The pickup lag of those passes; None before the file has one (then
        the open pass's own readings estimate it).
    results : list of PassResult
        The finished passes the basis rests on (:func:`basis_results`).
    notes : list of str
        Receives the numeric warnings met.

    Returns
    -------
    OpenTrack or None
        None without a machine, a steady part so far, or a usable point.
    """
    machine = rec.machine
    if machine is None or window.steady is None:
        return None
    with numeric_warnings(notes.append, f"{rec.source}: open pass {window.index}"):
        readings = tracking.pass_readings(rec, window)
        if shared is None:
            shared = tracking.file_lag(list(readings_seen) + [readings])
        pts = _points(rec, window, readings, shared, machine)
        if pts is None or not pts.usable.any():
            return None
        m, pts = _setting(rec, window, pts, machine)
        basis = fit.track_file.open_pass_basis(results, machine, m, pts)
        tr = fit.track.stiffness_track(m, pts, basis)
    return OpenTrack(int(window.index), tr)

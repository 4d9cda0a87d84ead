"""The chain's stages of a whole recording: reading it, finding its passes,
the file's pickup lag, and the reduce steps over its analysed passes (the
track basis, the spectrograms, the compaction curve, the amplitude
dependence, the map).

Each is a function of named values (:data:`pipeline.chain.declared.FILE_STAGES`
and :data:`~pipeline.chain.declared.REDUCE_STAGES`); a reduce step returns
the texts of what it has to say beside its result, for the runner to collect.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

# the map stage (pyproj, shapely) loads only for a log with position
# (``chain.steps_map`` at the call), and the viewer's helpers when a recording
# first reaches them (``outputs.viewer_data``)
from .. import chain, discovery, fit, io, outputs, segment, tracking
from ..errors import PipelineError
from ..io.atomic import file_sha256
from ..model import MachineError
from ..numeric import numeric_warnings
from ..results.file import STATUS_FAILED, FileResult
from . import read_unit


def failed_file(path: str, sha256: str, reason: str) -> FileResult:
    """An input that could not be read: status ``failed`` with the reason."""
    return FileResult(source=Path(path).name, path=path, sha256=sha256,
                      status=STATUS_FAILED, reason=reason)


def sha_or_empty(path: str) -> str:
    """The file's SHA-256, or '' when it cannot be read."""
    try:
        return file_sha256(path)
    except OSError:
        return ""


def read_log(path: str, machine_file, input_file, notes: list[str],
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
    return None, failed_file(path, sha_or_empty(path), reason)


def recording(unit, machine_file, input_file, notes: list[str]):
    """``(recording, files, None)`` of a unit of work, or ``(None, files,
    failed result)``; ``files`` is empty for a recording of one file."""
    if len(unit.paths) > 1:
        return read_unit.read_unit(unit, machine_file, input_file, notes, read_log)
    why = discovery.not_regular(unit.path)
    if why is not None:  # never opened: a named pipe would block the run
        return None, (), failed_file(unit.path, "", f"{Path(unit.path).name}: {why}")
    rec, failure = read_log(unit.path, machine_file, input_file, notes)
    return rec, (), failure


def viewer_traces(recording) -> tuple:
    """The viewer's traces of the recording's channels (by name) and its speed
    pickup, thinned while the recording is all that is held."""
    viewer = outputs.viewer_data
    traces = [viewer.channel_trace(recording.channels[n]) for n in sorted(recording.channels)]
    if recording.speed is not None:
        traces.append(viewer.speed_trace(recording.speed))
    return tuple(traces)


def windows(recording) -> list:
    """The recording's pass windows, in time order."""
    return list(segment.split_passes(recording))


def pickup_lag(readings, windows):
    """The file's speed-pickup lag from every pass's readings (None without passes)."""
    return tracking.file_lag(readings) if windows else None


def track_basis(passes, machine):
    """The stiffness tracks of passes without a sweep fit of their own, on the
    file's other passes, and the phase pulse's law decision
    (:func:`pipeline.fit.complete_tracks`).

    Returns
    -------
    passes : list of PassAnalysis
        The final pass results.
    file_notes : list of str
        What the basis has to say of the file.
    pass_notes : list of tuple of str
        Per pass, the warnings the basis added to it.

    Notes
    -----
    It changes the ``k1`` of passes without a sweep, whose views (made
    before) have no sweep envelopes to redraw, and of sweep passes whose law
    the phase pulse decided (:func:`pipeline.fit.law_pass.with_pulse_law`):
    their views keep the viscous fit's envelope, the fit the sweeps made.
    """
    done, file_notes = fit.complete_tracks(
        [p.result for p in passes], machine,
        [p.window.run_up is None and p.window.run_down is None for p in passes])
    final = [dataclasses.replace(p, result=r) for p, r in zip(passes, done, strict=True)]
    added = [after.result.warnings[len(before.result.warnings):]
             for before, after in zip(passes, final, strict=True)]
    return final, list(file_notes), added


def spectrograms(spectra) -> tuple[tuple, list[str]]:
    """The spectrograms made, and their notes and failures."""
    made, notes = [], []
    for spec, spec_notes, failure in spectra:
        notes.extend(spec_notes)
        if spec is not None:
            made.append(spec)
        else:
            notes.append(failure)
    return tuple(made), notes


def compaction(passes):
    """The file's compaction curve (None without passes)."""
    return fit.compaction_curve([p.result for p in passes]) if passes else None


def amplitude_dependence(passes, source: str) -> list[str]:
    """The soil's amplitude dependence where the file ran two settings, in words."""
    return [dep.text(source) for dep in fit.amplitude_dependence([p.result for p in passes])]


def lot_map(recording, passes, map_options, noted):
    """The map of a log with position (None without)."""
    if recording.gnss is None:
        return None
    return chain.steps_map.lot_map(recording, passes, map_options, noted)

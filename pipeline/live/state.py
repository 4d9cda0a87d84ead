"""The incremental analysis of one growing log file.

Each time the file has grown, :class:`LiveFile` is handed the recording read
so far (:func:`pipeline.io.read` keeps every complete message before the end
of a file still being written). It finds the passes with the same stage as
``analyze`` (:func:`pipeline.segment.split_passes`), takes those that have
closed, and runs each new one through the same per-pass work unit
(:func:`pipeline.chain.analyze_pass`), with the chain's reduce steps on the
passes seen so far (:data:`pipeline.chain.REDUCE_STAGES`: the stiffness
tracks on the file's basis, the compaction curve, the map) and the pickup
lag from their readings. What it hands the outputs is a
:class:`~pipeline.results.file.FileResult`, as ``analyze`` makes.

These rows are provisional: when ``live`` ends, the offline analysis of the
final files replaces them (:mod:`pipeline.live.runner`).
"""

from __future__ import annotations

import math

# the outputs' drawing helpers load with the first pass closed
# (``outputs.pass_view`` at the call)
from .. import outputs, segment, tracking
from ..chain import declared, runner
from ..chain.steps_pass import readings_and_spectrograms
from ..chain.told import Told
from ..numeric import numeric_warnings
from ..results.file import STATUS_READ, FileResult
from . import open_pass

#: Data needed past a pass's window before it counts as closed (s): the
#: window's end (an end marker, or the vibration's stop plus the segmenter's
#: margin) then no longer moves as more data come.
CLOSE_MARGIN_S = 0.5
#: Warnings about reading a file that is still being written, which are not
#: problems of the data while the logger is still writing (the final
#: analysis, on the closed file, says them if they still hold).
GROWING_FILE_WARNINGS = ("data end early, at byte", "the file grew by")


def live_end_s(rec) -> float:
    """Where every channel of a growing recording has data (s from its time zero).

    The end of the shortest channel: the others' last block is already in the
    file, its own is still in the logger's buffer.
    """
    ends = [c.t_end_s for c in rec.channels.values()]
    if rec.speed is not None and rec.speed.t_s.size:
        ends.append(float(rec.speed.t_s[-1]))
    end = min(ends) if ends else 0.0
    return min(end, segment.file_end_s(rec))


def closed(windows, end_s: float) -> list:
    """The windows that end ``CLOSE_MARGIN_S`` or more before ``end_s``."""
    return [w for w in windows if w.t_end_s <= end_s - CLOSE_MARGIN_S]


def _finite(v) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


class LiveFile:
    """One log file's passes, analysed as they close.

    Parameters
    ----------
    path : str
        The log file (as given: the tables name it by its file name).
    map_options : dict or None
        As for :func:`pipeline.chain.analyze_file`.
    done : set of int
        Pass indices already reported by an earlier run on the same output
        folder (resume): analysed again for the file-level steps, but not
        announced again.
    """

    def __init__(self, path: str, map_options: dict | None = None,
                 done: set[int] | None = None) -> None:
        self.path = path
        self.map_options = map_options
        self.reported: set[int] = set(done or ())
        self.readings: dict[int, object] = {}
        self.passes: dict[int, object] = {}  # index -> PassAnalysis, its track not completed
        self.notes: list[str] = []
        self.fr = None  # the latest FileResult
        self.open_window = None  # the pass still running, if any
        self.shared = None  # the pickup lag of the passes analysed
        self.end_s = 0.0

    def update(self, rec, final: bool = False) -> list[int]:
        """Analyse the passes of ``rec`` that closed since the last call.

        ``final``: the logger has closed the file, so every pass found is
        taken, as ``analyze`` takes them (one cut by the file's end is
        ``incomplete``). Returns the indices of the passes newly analysed (in
        order); the file's :attr:`fr` is remade when there is any.
        """
        self.end_s = segment.file_end_s(rec) if final else live_end_s(rec)
        with numeric_warnings(self.notes.append, f"{rec.source}: pass finding"):
            windows = segment.split_passes(rec)
        done = list(windows) if final else closed(windows, self.end_s)
        self.open_window = next((w for w in windows if w not in done), None)
        new = [w for w in done if w.index not in self.passes]
        if not new and self.fr is not None:
            return []
        for w, r in zip(new, _readings(rec, new), strict=True):
            self.readings[w.index] = r
        shared = (tracking.file_lag([self.readings[k] for k in sorted(self.readings)])
                  if self.readings else None)
        self.shared = shared
        machine = runner.machine_mapping(rec.machine)
        drawing = {"columns": (), "rate_hz": outputs.pass_view.ANIMATION_RATE_HZ}
        for w in new:
            pa, _view, notes = runner.analyze_pass(rec, w, self.readings[w.index], shared, False,
                                                  drawing)
            self.notes.extend(notes)
            self.passes[w.index] = pa
        self.fr = self._file_result(rec, shared, machine)
        return [w.index for w in new]

    def _file_result(self, rec, shared, machine):
        """The FileResult of the passes analysed so far, the chain's reduce steps run."""
        told = Told(rec.source, [w for w in rec.warnings
                                 if not w.message.startswith(GROWING_FILE_WARNINGS)])
        for text in self.notes:
            told.note(text)
        values = {"passes": [self.passes[k] for k in sorted(self.passes)],
                  "machine": rec.machine, "source": rec.source, "recording": rec,
                  "map_options": self.map_options, "noted": told.at, "spectra": [],
                  "compaction": None, "lot_map": None}
        for p in values["passes"]:
            told.of_pass(p.window, p.result.warnings)
        if values["passes"]:
            for stage in declared.REDUCE_STAGES:
                runner.reduce(stage, values, told)
        return FileResult(
            source=rec.source, path=self.path, sha256=rec.sha256, status=STATUS_READ,
            format=rec.format, t0_ns=int(rec.t0_ns), duration_s=float(self.end_s),
            machine=machine, machine_source=rec.machine_source,
            pickup_lag_s=None if shared is None else _finite(shared.lag_s),
            pickup_lag_std_s=None if shared is None else _finite(shared.lag_std_s),
            passes=tuple(values["passes"]), diagnostics=tuple(told.diagnostics),
            compaction=values["compaction"], processing=tuple(rec.processing),
            lot_map=values["lot_map"])

    def open_track(self, rec, earlier: list | None = None):
        """The provisional track of the pass still being driven
        (:func:`pipeline.live.open_pass.open_track`), on the basis of this
        file's finished passes, or of ``earlier`` (the results of the file
        before it) while it has none; None without an open steady part."""
        w = self.open_window
        if w is None or w.steady is None:
            return None
        finished = [p.result for p in self.fr.passes] if self.fr is not None else []
        seen = [self.readings[k] for k in sorted(self.readings)]
        return open_pass.open_track(rec, w, seen, self.shared,
                                    open_pass.basis_results(finished, earlier or []),
                                    [])  # provisional: its warnings are the closed pass's

    def unreported(self) -> list[int]:
        """Indices analysed but not yet announced; marks them announced."""
        out = [k for k in sorted(self.passes) if k not in self.reported]
        self.reported.update(out)
        return out


def _readings(rec, windows) -> list:
    """The excitation tracker's readings of ``windows`` (no spectrograms)."""
    if not windows:
        return []
    readings, _ = readings_and_spectrograms(rec, windows, 1, names=())
    return readings

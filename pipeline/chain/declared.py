"""The per-recording chain, declared once: every stage with its inputs and outputs.

A :class:`Stage` names a function, the values it reads and the values it
makes. The chain is three tuples, run in this order by
:func:`pipeline.chain.runner.analyze_file` (``analyze``, the notebook, the
benchmarks and the tests all run it; ``live`` runs its per-pass part as each
pass closes):

- :data:`FILE_STAGES`, once per recording: read it, thin its traces for the
  viewer while it is all that is held, find its passes, the tracker's
  readings of each (and the spectrograms, in the same pool), the file's pickup
  lag;
- :data:`PASS_STAGES`, once per pass (a map: any worker, any order; results
  taken in pass order): excitation, quality, orders, chassis, curves, peaks,
  indicators, the ``k1`` fit and the envelopes it compared, the view the
  outputs draw;
- :data:`REDUCE_STAGES`, once per recording over its analysed passes (re-run
  when more passes arrive): the track basis that makes the final pass results,
  the spectrograms, the compaction curve, the amplitude dependence, the map.

The stage functions are in :mod:`.steps_file`, :mod:`.steps_pass`.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass

from . import steps_file, steps_pass

#: What a stage's failure costs: the recording (no analysis), the pass (a
#: ``not_identifiable`` row with the error), or nothing but a diagnostic.
ON_ERROR = ("file", "pass", "note")


@dataclass(frozen=True)
class Stage:
    """One stage of the chain.

    Attributes
    ----------
    name : str
        Its name in the chain, in diagnostics and in the timing hooks.
    fn : callable
        A pure function of ``inputs`` (by keyword) returning ``outputs``
        (the value itself when one, a tuple when several).
    inputs, outputs : tuple of str
        The names of the values it reads and makes.
    on_error : str
        One of ``ON_ERROR``.
    what : str
        Its work in words, for its numeric warnings and failures ('' for
        stages inside a pass, whose warnings name the pass).
    """

    name: str
    fn: Callable
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    on_error: str
    what: str = ""

    def __post_init__(self) -> None:
        if self.on_error not in ON_ERROR:
            raise ValueError(f"stage {self.name}: on_error {self.on_error!r} not in {ON_ERROR}")
        params = tuple(inspect.signature(self.fn).parameters)
        if params != self.inputs:
            raise ValueError(f"stage {self.name}: inputs {self.inputs} but {self.fn.__name__} "
                             f"takes {params}")

    def run(self, values: dict):
        """The stage's outputs from ``values``, as a dict of its output names."""
        out = self.fn(**{k: values[k] for k in self.inputs})
        return dict(zip(self.outputs, out if len(self.outputs) > 1 else (out,), strict=True))


_FINDING = "pass finding and excitation tracking"

FILE_STAGES: tuple[Stage, ...] = (
    Stage("read", steps_file.recording, ("unit", "machine_file", "input_file", "notes"),
          ("recording", "files", "failure"), "file"),
    Stage("viewer_traces", steps_file.viewer_traces, ("recording",), ("traces",), "file"),
    Stage("passes", steps_file.windows, ("recording",), ("windows",), "file", _FINDING),
    Stage("readings", steps_pass.readings_and_spectrograms,
          ("recording", "windows", "workers", "names"), ("readings", "spectra"), "file",
          _FINDING),
    Stage("pickup_lag", steps_file.pickup_lag, ("readings", "windows"), ("pickup_lag",), "file",
          _FINDING),
)

PASS_STAGES: tuple[Stage, ...] = (
    Stage("excitation", steps_pass.excitation, ("recording", "window", "readings", "pickup_lag"),
          ("excitation",), "pass"),
    Stage("quality", steps_pass.quality, ("recording", "window"), ("quality",), "pass"),
    Stage("orders", steps_pass.orders, ("recording", "window", "excitation", "machine"),
          ("orders",), "pass"),
    Stage("chassis", steps_pass.chassis, ("orders", "excitation", "machine"), ("chassis",),
          "pass"),
    Stage("curves", steps_pass.curves, ("window", "excitation", "chassis"), ("curves",), "pass"),
    Stage("peaks", steps_pass.peaks, ("curves",), ("peaks",), "pass"),
    Stage("indicators", steps_pass.indicators, ("orders", "excitation", "window", "machine"),
          ("indicators",), "pass"),
    Stage("fit", steps_pass.k1_fit, ("recording", "window", "quality", "excitation", "orders",
                                     "chassis", "indicators", "curves", "peaks"), ("result",),
          "pass"),
    Stage("envelopes", steps_pass.envelopes, ("recording", "window", "excitation", "curves",
                                              "result"), ("sweeps",), "pass"),
)

#: The pass's last stage, run whether or not the others failed.
VIEW_STAGE = Stage("view", steps_pass.view, ("analysis", "keep_orders", "drawing"),
                   ("analysis", "view"), "pass")

REDUCE_STAGES: tuple[Stage, ...] = (
    Stage("track_basis", steps_file.track_basis, ("passes", "machine"),
          ("passes", "file_notes", "pass_notes"), "note", "stiffness tracks"),
    Stage("spectrograms", steps_file.spectrograms, ("spectra",), ("spectrograms", "file_notes"),
          "note", "spectrograms"),
    Stage("compaction", steps_file.compaction, ("passes",), ("compaction",), "note",
          "compaction curve"),
    Stage("amplitude_dependence", steps_file.amplitude_dependence, ("passes", "source"),
          ("file_notes",), "note", "amplitude dependence"),
    Stage("lot_map", steps_file.lot_map, ("recording", "passes", "map_options", "noted"),
          ("lot_map",), "note", "map of the lot"),
)

"""What the analysis of one input hands to the outputs: tables, summary, .rrd, report.

Small frozen dataclasses, picklable, so the per-file task can run in a local
process or on a Dask worker and ship its result back to the writer.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..recording import PassWindow
from .diagnostic import Diagnostic
from .fit import CompactionCurve, PassResult, SweepEnvelopes
from .segment import PassQuality
from .spectral import Indicators, ResonancePeak, ResponseCurve, Spectrogram
from .view import PassView

if TYPE_CHECKING:  # annotations only: the tracked phase's interpolant needs scipy
    from .tracking import ChassisMotion, Excitation, OrderAmplitudes

STATUS_READ = "read"
STATUS_FAILED = "failed"


@dataclass(frozen=True)
class Trace:
    """A signal as drawn in the viewer, possibly reduced to a min/max envelope.

    Attributes
    ----------
    name : str
        Channel name (``drum_accel``, ``vibrator_rpm``, ...).
    t_s : ndarray
        Times, seconds from the recording's time zero.
    values : ndarray
        Values in ``unit``; NaN where invalid.
    unit : str
    decimation : int
        1 for raw samples; otherwise the number of raw samples per
        (min, max) pair of the envelope.
    """

    name: str
    t_s: np.ndarray
    values: np.ndarray
    unit: str
    decimation: int = 1


@dataclass(frozen=True)
class PassAnalysis:
    """One pass through every stage; stage results are None where a stage failed.

    ``excitation``, ``orders``, ``chassis`` and ``indicators`` grow with the
    pass's length: the analysis keeps them only when asked to
    (``keep_orders``), and otherwise hands the outputs the pass's
    :class:`~.pass_view.PassView` instead (``FileResult.views``).
    """

    window: PassWindow
    result: PassResult
    quality: PassQuality | None = None
    excitation: Excitation | None = None
    orders: OrderAmplitudes | None = None
    chassis: ChassisMotion | None = None
    curves: tuple[ResponseCurve, ...] = ()
    peaks: tuple[ResonancePeak, ...] = ()
    indicators: Indicators | None = None
    sweeps: tuple[SweepEnvelopes, ...] = ()


@dataclass(frozen=True)
class FileResult:
    """The analysis of one input file.

    ``status`` is ``read`` (the file was read; its passes may still be bad) or
    ``failed`` (nothing could be analyzed; ``reason`` says why).
    ``diagnostics`` holds the recording's warnings, then the stages' and the
    passes' in the order the chain met them; ``warnings`` is their text.
    ``machine`` maps the contract keys to the values used. ``views`` holds
    what the recording and the report draw of each pass, made as the pass was
    analysed (:mod:`.pass_view`; empty when the passes themselves still hold
    their frame-rate arrays, see :func:`.pass_view.file_views`); no
    parameter of the results, it is not in the summary. ``files`` names the
    input files of a recording across rotated files, each ``file``, ``path``,
    ``sha256``, ``status`` (``read`` or ``failed``, with ``reason``) and the
    span it covers (``t_start_s``, ``t_end_s``, from the recording's first
    sample); empty for a recording of one file. ``apart`` says, in words, why
    a neighbouring file did not join the recording.
    """

    source: str
    path: str
    sha256: str
    status: str
    reason: str = ""
    format: str = ""
    t0_ns: int = 0
    duration_s: float = 0.0
    machine: dict[str, object] | None = None
    machine_source: str = ""
    pickup_lag_s: float | None = None
    pickup_lag_std_s: float | None = None
    passes: tuple[PassAnalysis, ...] = ()
    diagnostics: tuple[Diagnostic, ...] = ()
    traces: tuple[Trace, ...] = ()
    spectrograms: tuple[Spectrogram, ...] = ()
    compaction: CompactionCurve | None = None
    processing: tuple[str, ...] = ()
    lot_map: object | None = None  # pipeline.maps.LotMap, for logs with position
    views: tuple[PassView, ...] = ()
    files: tuple[dict[str, object], ...] = ()
    apart: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.status == STATUS_READ

    @property
    def warnings(self) -> tuple[str, ...]:
        """The diagnostics' texts, in full, in order."""
        return tuple(d.text for d in self.diagnostics)

    @property
    def pass_results(self) -> list[PassResult]:
        return [p.result for p in self.passes]

    def trace(self, name: str) -> Trace | None:
        return next((t for t in self.traces if t.name == name), None)

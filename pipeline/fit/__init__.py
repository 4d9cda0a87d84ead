"""The ``k1`` fit per pass, its interval and status, the compaction curve, the
operating advice and the 1-DOF readings."""

from .compaction import compaction_curve
from .passfit import fit_pass
from .timefit import fit_k1
from .track_file import complete_tracks
from .types import CONTRACT_COLUMNS, STATUSES, CompactionCurve, FittedCurve, K1Fit, PassResult

__all__ = [
    "complete_tracks",
    "CONTRACT_COLUMNS", "STATUSES", "CompactionCurve", "FittedCurve", "K1Fit", "PassResult",
    "compaction_curve", "fit_k1", "fit_pass",
]

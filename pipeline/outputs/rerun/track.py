"""The stiffness track in the Rerun recording: per pass, ``k1`` and its 95 %
band in MN/m (as the report reads it) as series on the signals' time axis
(``/k1_track``)."""

from __future__ import annotations

import numpy as np
import rerun as rr

from ...results.file import FileResult
from .layout import TIMELINE

#: k1, and the band's edges in a lighter tone.
K1_COLOR, BAND_COLOR = (20, 110, 60), (140, 200, 160)


def _line(rec: rr.RecordingStream, path: str, t_s: np.ndarray, values: np.ndarray,
          name: str, color: tuple[int, int, int], width: float) -> None:
    rec.log(path, rr.SeriesLines(names=name, colors=[color], widths=width), static=True)
    rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=t_s)],
                     columns=rr.Scalars.columns(scalars=values))


def log_track(rec: rr.RecordingStream, fr: FileResult) -> None:
    """Each pass's track points with a value: ``k1``, low and high (MN/m)."""
    for p in fr.passes:
        tr = p.result.track
        if tr is None:
            continue
        have = np.isfinite(tr.k1_n_per_m)
        if not have.any():
            continue
        t = np.asarray(tr.t_s, np.float64)[have]
        base = f"/k1_track/pass_{p.result.pass_no}"
        _line(rec, f"{base}/k1", t, tr.k1_n_per_m[have] / 1e6, f"k1 pass {p.result.pass_no} "
              f"({tr.evidence}, MN/m)", K1_COLOR, 2.0)
        _line(rec, f"{base}/low", t, tr.k1_low_n_per_m[have] / 1e6, "95 % low", BAND_COLOR, 1.0)
        _line(rec, f"{base}/high", t, tr.k1_high_n_per_m[have] / 1e6, "95 % high", BAND_COLOR,
              1.0)

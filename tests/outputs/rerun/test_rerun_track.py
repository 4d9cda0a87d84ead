"""The stiffness track in the recording: on the signals' timeline, with its band."""

import dataclasses

import numpy as np

from pipeline.outputs.rerun import log as rerun_log
from pipeline.results.fit import StiffnessTrack
from tests.outputs.rerun.test_rerun_log import _seconds, read_entity


def test_track_series_on_the_signals_timeline(tmp_path, file_result):
    t = np.linspace(5.0, 9.0, 41)
    k1 = 2e7 * (1 + 0.1 * np.sin(t))
    flag = np.array(["good"] * 41, dtype="<U7")
    flag[3] = "lifted"
    k1[3] = np.nan
    track = StiffnessTrack(t, k1, 0.95 * k1, 1.05 * k1, np.full(41, 5e4), np.full(41, 264.0),
                           "amplitude", flag, 0.28, np.full(41, 0.01), np.full(41, 0.02), "sweep")
    p0 = file_result.passes[0]
    passes = (dataclasses.replace(p0, result=dataclasses.replace(p0.result, track=track)),
              *file_result.passes[1:])
    fr = dataclasses.replace(file_result, passes=passes)
    path = tmp_path / "track.rrd"
    rerun_log.write_rrd(path, fr)
    n = p0.result.pass_no
    for name, want in (("k1", k1), ("low", 0.95 * k1), ("high", 1.05 * k1)):
        d = read_entity(path, f"/k1_track/pass_{n}/{name}")
        got = np.array([v[0] for v in d["Scalars:scalars"]])
        have = np.isfinite(want)
        np.testing.assert_allclose(got, want[have] / 1e6)  # MN/m, as the report reads
        # the same timeline as the accelerations: the viewer draws them together
        np.testing.assert_allclose(_seconds(d[rerun_log.TIMELINE]), t[have], atol=1e-9)

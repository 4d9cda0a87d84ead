"""The fit's sweep envelopes come from the recording's drum channel, whatever its length."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pipeline.fit import compared_envelopes
from pipeline.outputs.viewer_data import MAX_RAW_POINTS, channel_trace
from pipeline.recording import Channel
from tests.outputs import synthetic


@pytest.fixture(scope="module")
def file_result():
    """The hand-built analysed log: two passes, the second with no k1."""
    return synthetic.build(fail_pass=2)


def test_a_drum_channel_too_long_to_draw_raw_still_gives_the_measured_envelope(file_result):
    """A drum channel past the viewer's raw-sample limit is drawn as a min/max
    envelope, yet the fit's measured sweep envelope (computed from the channel
    itself) is there and is the one the short log gives."""
    p = file_result.passes[0]
    short = synthetic.compared(file_result, p)
    assert short and all(s.measured_a1_m is not None for s in short)
    tr = file_result.trace("drum_accel")
    extra = MAX_RAW_POINTS + 50_000  # zeros after the log: the passes' spans are unchanged
    values = np.concatenate([np.nan_to_num(tr.values), np.zeros(extra)]).astype(np.float32)
    drum = Channel("drum_accel", float(tr.t_s[0]), synthetic.RATE_HZ, values,
                   np.zeros(values.size, np.uint8))
    assert channel_trace(drum).decimation > 1  # the viewer gets an envelope, not the samples
    rec = SimpleNamespace(machine=synthetic.machine(), channels={"drum_accel": drum})
    long = compared_envelopes(rec, p.window, p.excitation, p.curves, p.result)
    assert [s.direction for s in long] == [s.direction for s in short]
    for a, b in zip(long, short, strict=True):
        np.testing.assert_allclose(a.measured_a1_m, b.measured_a1_m, rtol=1e-6, equal_nan=True)
        np.testing.assert_allclose(a.simulated_a1_m, b.simulated_a1_m, rtol=1e-12)


def test_the_chain_hands_each_pass_its_envelopes(file_result):
    """Every pass with a reported k1 carries the envelopes its view draws."""
    for p in file_result.passes:
        k1 = p.result.row["k1_n_per_m"]
        assert bool(p.sweeps) == bool(np.isfinite(k1)), p.result.pass_no

"""split_passes against synthetic recordings with a known speed profile."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.recording import PassMarker, SpeedSeries
from pipeline.segment import split_passes
from pipeline.segment.passes import PASS_MARGIN_S

from . import synth

TOL_S = 0.5


def _window(p: synth.TruePass):
    """Vibration interval padded like the markers of the project's logs."""
    return (p.run_up_start_s - PASS_MARGIN_S, p.run_down_end_s + PASS_MARGIN_S)


def _true_subwindows(p: synth.TruePass):
    return ((p.run_up_start_s, p.steady_start_s), (p.steady_start_s, p.run_down_start_s),
            (p.run_down_start_s, p.run_down_end_s))


def _assert_close(found, expected, tol=TOL_S):
    assert found is not None
    assert abs(found[0] - expected[0]) < tol and abs(found[1] - expected[1]) < tol, (
        found, expected)


@pytest.mark.parametrize("shape", ["cosine", "linear"])
def test_speed_only_finds_true_subwindows(shape):
    truth = synth.layout(3)
    passes = split_passes(synth.recording(truth, shape=shape))
    assert [p.index for p in passes] == [1, 2, 3]
    for p, t in zip(passes, truth, strict=True):
        assert p.found_by == "speed" and not p.incomplete
        _assert_close((p.t_start_s, p.t_end_s), _window(t))
        for found, expected in zip((p.run_up, p.steady, p.run_down), _true_subwindows(t),
                                   strict=True):
            _assert_close(found, expected)


def test_markers_bracketing_idle_agree_with_speed_only():
    truth = synth.layout(3)
    by_speed = split_passes(synth.recording(truth))
    by_markers = split_passes(synth.recording(truth, markers_pad_s=1.5))
    assert len(by_markers) == 3
    for m, s, t in zip(by_markers, by_speed, truth, strict=True):
        assert m.found_by == "markers"
        # The pass window is the marked one, idle included ...
        assert m.t_start_s == pytest.approx(t.run_up_start_s - 1.5)
        assert m.t_end_s == pytest.approx(t.run_down_end_s + 1.5)
        # ... the sub-windows are not: the run-up starts where the speed rises.
        for a, b in zip((m.run_up, m.steady, m.run_down), (s.run_up, s.steady, s.run_down),
                        strict=True):
            _assert_close(a, b)
        _assert_close(m.run_up, _true_subwindows(t)[0])
        _assert_close(m.run_down, _true_subwindows(t)[2])


def test_energy_only_finds_the_passes():
    truth = synth.layout(3)
    passes = split_passes(synth.recording(truth, with_speed=False))
    assert len(passes) == 3
    for p, t in zip(passes, truth, strict=True):
        assert p.found_by == "energy"
        # The 0.5 s RMS envelope blurs the edges and the weak start of a
        # raised-cosine run-up hides in the noise: a looser tolerance.
        _assert_close((p.t_start_s, p.t_end_s), _window(t), 1.0)
        _assert_close(p.steady, (t.steady_start_s, t.run_down_start_s), 0.5)


def test_dead_pickup_falls_back_to_energy():
    truth = synth.layout(2)
    rec = synth.recording(truth)
    rec.speed = SpeedSeries(rec.speed.t_s, np.zeros_like(rec.speed.rpm))
    passes = split_passes(rec)
    assert [p.found_by for p in passes] == ["energy", "energy"]


def test_truncated_file_marks_the_cut_pass_incomplete():
    truth = synth.layout(3)
    cut = truth[1].steady_start_s + 4.0
    passes = split_passes(synth.recording(truth, complete_until_s=cut))
    assert len(passes) == 2
    assert not passes[0].incomplete
    assert passes[1].incomplete and passes[1].t_end_s == pytest.approx(cut)
    assert passes[1].run_down is None
    assert any("run_down" in n for n in passes[1].notes)
    _assert_close(passes[1].run_up, _true_subwindows(truth[1])[0])


def test_file_ending_inside_a_pass_is_incomplete():
    truth = synth.layout(2)
    end = truth[1].steady_start_s + 2.0
    passes = split_passes(synth.recording(truth, duration_s=end))
    assert [p.incomplete for p in passes] == [False, True]


def test_start_marker_without_end_closes_at_the_data_end_when_vibration_stopped():
    truth = synth.layout(2)
    rec = synth.recording(truth, markers_pad_s=1.0)
    rec.pass_markers = rec.pass_markers[:-1]  # the last end marker is lost
    passes = split_passes(rec)
    # the vibration ran down and stopped inside the data: the whole pass is here
    assert [p.incomplete for p in passes] == [False, False]
    assert any("no end marker" in n for n in passes[1].notes)
    assert passes[1].t_end_s == pytest.approx(rec.t_end_s)
    _assert_close(passes[1].run_down, _true_subwindows(truth[1])[2])


def test_lost_start_marker_mid_file_keeps_every_pass():
    # A corrupt chunk took pass 2's start marker: pairing the rest in order
    # would lose pass 2 and shift pass 3; the vibration decides instead.
    truth = synth.layout(3)
    rec = synth.recording(truth, markers_pad_s=1.0)
    rec.pass_markers = [m for m in rec.pass_markers if not (m.pass_no == 2 and m.event == "start")]
    passes = split_passes(rec)
    assert [p.incomplete for p in passes] == [False, False, False]
    for p, t in zip(passes, truth, strict=True):
        _assert_close(p.run_up, _true_subwindows(t)[0])
        _assert_close(p.run_down, _true_subwindows(t)[2])
    assert "pass markers do not pair up" in passes[0].notes[0]


def test_vibration_on_at_file_start_has_no_run_up():
    truth = synth.layout(2, t_first_s=-5.0)  # the first pass began before the log
    rec = synth.recording(truth, duration_s=truth[1].run_down_end_s + 3.0)
    passes = split_passes(rec)
    assert len(passes) == 2
    assert passes[0].incomplete and passes[0].run_up is None
    assert passes[0].t_start_s == pytest.approx(0.0)
    assert not passes[1].incomplete and passes[1].run_up is not None


def _with_speed_damage(rec, t0, t1, how):
    t, rpm = rec.speed.t_s.copy(), rec.speed.rpm.copy()
    inside = (t >= t0) & (t < t1)
    if how == "nan":
        rpm[inside] = np.nan
    elif how == "zero":
        rpm[inside] = 0.0
    else:  # samples missing altogether
        t, rpm = t[~inside], rpm[~inside]
    return dataclasses.replace(rec, speed=SpeedSeries(t, rpm))


@pytest.mark.parametrize(("how", "length_s"), [("nan", 2.5), ("gap", 2.5), ("zero", 0.6)])
@pytest.mark.parametrize("where", ["steady", "run_up"])
def test_speed_dropout_does_not_split_a_pass(how, length_s, where):
    truth = synth.layout(3)
    p = truth[1]
    t0 = p.steady_start_s + 3.0 if where == "steady" else p.run_up_start_s + 1.0
    rec = _with_speed_damage(synth.recording(truth), t0, t0 + length_s, how)
    passes = split_passes(rec)
    assert len(passes) == 3
    _assert_close((passes[1].t_start_s, passes[1].t_end_s), _window(p))
    if where == "steady":
        _assert_close(passes[1].steady, (p.steady_start_s, p.run_down_start_s))


def test_speed_spike_in_idle_is_not_a_pass():
    truth = synth.layout(2)
    rec = synth.recording(truth)
    rpm = rec.speed.rpm.copy()
    k = int(np.searchsorted(rec.speed.t_s, truth[0].run_down_end_s + 2.0))
    rpm[k:k + 2] = 2600.0
    passes = split_passes(dataclasses.replace(rec, speed=SpeedSeries(rec.speed.t_s, rpm)))
    assert len(passes) == 2


def test_pass_that_only_peaks_has_no_steady():
    truth = synth.layout(1, steady_s=0.2)
    (p,) = split_passes(synth.recording(truth))
    assert p.steady is None
    assert any(n.startswith("steady: missing") for n in p.notes)
    _assert_close(p.run_up, (truth[0].run_up_start_s, truth[0].steady_start_s + 0.1))


def test_low_speed_pass_keeps_its_own_operating_level():
    truth = synth.layout(3, op_rpm=(2400.0, 900.0, 2400.0))
    passes = split_passes(synth.recording(truth))
    assert len(passes) == 3
    _assert_close(passes[1].steady, (truth[1].steady_start_s, truth[1].run_down_start_s))


def test_no_vibration_no_passes():
    truth = synth.layout(1)
    rec = synth.recording(truth, duration_s=truth[0].run_up_start_s - 0.5)
    assert split_passes(rec) == []


def test_markers_out_of_order_and_renumbered():
    truth = synth.layout(2)
    rec = synth.recording(truth, markers_pad_s=1.0)
    rec.pass_markers = [PassMarker(m.t_s, 7 + m.pass_no, m.event)
                        for m in reversed(rec.pass_markers)]
    passes = split_passes(rec)
    assert [p.index for p in passes] == [1, 2]
    assert passes[0].t_start_s < passes[1].t_start_s


def test_pass_missed_by_a_dead_pickup_comes_from_the_drum():
    truth = synth.layout(3)
    p = truth[1]
    rec = _with_speed_damage(synth.recording(truth), p.run_up_start_s - 1.0,
                             p.run_down_end_s + 1.0, "gap")
    passes = split_passes(rec)
    assert [q.found_by for q in passes] == ["speed", "energy", "speed"]
    assert [q.index for q in passes] == [1, 2, 3]
    _assert_close(passes[1].steady, (p.steady_start_s, p.run_down_start_s))


def test_markers_without_speed_take_subwindows_from_the_drum():
    truth = synth.layout(2)
    passes = split_passes(synth.recording(truth, markers_pad_s=1.0, with_speed=False))
    assert [p.found_by for p in passes] == ["markers", "markers"]
    for p, t in zip(passes, truth, strict=True):
        assert any("RMS envelope" in n for n in p.notes)
        _assert_close(p.steady, (t.steady_start_s, t.run_down_start_s))


@pytest.mark.parametrize("seed", range(40))
def test_random_speed_dropouts_never_split_or_add_passes(seed):
    truth = synth.layout(3)
    rec = synth.recording(truth, seed=seed)
    rng = np.random.default_rng(100 + seed)
    bursts: list[tuple[float, float]] = []
    while len(bursts) < 6:
        # Bursts inside the vibration (NaN, missing or zero readings), up to
        # 1.4 s, 1.5 s apart (longer ones are a stop by design), the vibration's
        # first and last 0.5 s intact (zeros there look like rest).
        p = truth[rng.integers(3)]
        t0 = rng.uniform(p.run_up_start_s + 0.5, p.run_down_end_s - 1.5)
        t1 = min(t0 + rng.uniform(0.05, 1.4), p.run_down_end_s - 0.5)
        if any(t0 < b1 + 1.5 and b0 < t1 + 1.5 for b0, b1 in bursts):
            continue
        bursts.append((t0, t1))
        rec = _with_speed_damage(rec, t0, t1, ["nan", "gap", "zero"][rng.integers(3)])
    passes = split_passes(rec)
    assert len(passes) == 3
    for q, p in zip(passes, truth, strict=True):
        _assert_close((q.t_start_s, q.t_end_s), _window(p))


def test_one_short_pass_in_a_long_idle_log():
    # Vibration in well under 1 % of the samples; a few idle spikes higher still.
    truth = synth.layout(1, t_first_s=1500.0, steady_s=4.0)
    rec = synth.recording(truth, duration_s=2000.0)
    rpm = rec.speed.rpm.copy()
    rpm[[100, 5000, 20000]] = 4000.0
    passes = split_passes(dataclasses.replace(rec, speed=SpeedSeries(rec.speed.t_s, rpm)))
    assert len(passes) == 1 and passes[0].found_by == "speed"
    _assert_close(passes[0].steady, _true_subwindows(truth[0])[1])

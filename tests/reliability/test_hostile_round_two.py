"""The second hostile corpus: absurd values inside good files, conflicting
publishers, clock jumps on channels without a counter, library warnings.

Each input is made as another tool would write it (the official ``mcap``
Writer, JSON or protobuf), from a short simulated one-pass log with ground
truth (``k1 = 2e7 N/m``); the good data beside the damage must keep the pass.
"""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pipeline.io as pio
from pipeline.chain import analyze_file
from pipeline.recording import FLAG_ABSURD, FLAG_CONFLICT

from . import corpus as cp
from .checks import read_ok, warning
from .test_analyze_corpus import (  # noqa: F401 - simulated is a fixture
    ANALYZE_BOUND_S,
    assert_k1_near_truth,
    simulated,
)

HOUR_NS = 3600 * 10**9
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def messages(simulated):  # noqa: F811 - the imported fixture
    """``[topic, payload, log_time]`` of the simulated log (payloads to damage), and
    its machine as a ``roller`` record."""
    return cp.contract_messages(simulated), simulated.machine.to_mapping()


def analyzed(bounded, path):
    out = bounded(analyze_file, str(path), timeout_s=ANALYZE_BOUND_S)
    assert not out.raised, f"analyze_file raised {out.error_type}: {out.error_text}"
    fr = out.value
    assert fr.status == "read", fr.reason
    (pa,) = fr.passes
    return fr, pa


def on(msgs, topic):
    return [m for m in msgs if m[0] == topic]


# -- 1. absurd values in a good file ------------------------------------------------------
def _absurd(messages):
    msgs = copy.deepcopy(messages[0])
    speed = on(msgs, "/vibrator/speed")
    speed[100][1]["rpm"] = float("inf")
    speed[300][1]["rpm"] = 1e308
    speed[301][1]["rpm"] = -3000.0
    speed[400][1]["t_ns"] = 1  # 1970: outside the file's time span
    msgs.append(["/pass/event", {"t_ns": 2**62, "pass": 2, "event": "start"}, 2**62])  # 2116
    drum = on(msgs, "/drum/accel")
    drum[60][1]["samples"][5] = 1e30
    drum[61][1]["samples"][7] = float("inf")
    on(msgs, "/frame/front/accel")[70][1]["samples"][3] = -1e9
    return msgs


@pytest.mark.parametrize("encoding", ["protobuf", "json"])
def test_absurd_values_are_masked_and_named_not_fatal(bounded, tmp_path, messages, encoding):
    path = cp.write_raw(tmp_path / "absurd.mcap", _absurd(messages), metadata=messages[1],
                        encoding=encoding)
    rec = read_ok(bounded(pio.read, path), path)
    # exactly the written absurd samples are masked, at their times
    drum = rec.channels["drum_accel"]
    hit = np.flatnonzero(drum.flags & FLAG_ABSURD)
    assert np.allclose(drum.t0_s + hit / drum.rate_hz, [60 * cp.BLOCK / 1000 + 0.005,
                                                        61 * cp.BLOCK / 1000 + 0.007])
    front = rec.channels["frame_front_accel"]
    assert np.count_nonzero(front.flags & FLAG_ABSURD) == 1
    assert warning(rec, "drum_accel", "1 absurd sample(s) masked", "1e+30 m/s^2",
                   "no drum_range_mps2 declared")
    assert warning(rec, "drum_accel", "1 infinite sample(s)")
    assert warning(rec, "frame_front_accel", "absurd sample(s) masked", "1e+09 m/s^2")
    w = warning(rec, "/vibrator/speed", "2 absurd speed sample(s) masked", "1e+308 to inf rpm",
                "above 6000 rpm", "from t=2.000 s to t=6.000 s", "2 run(s)")
    assert w.t_s == pytest.approx(2.0)
    assert warning(rec, "/vibrator/speed", "1 negative speed sample(s) masked", "-3000 rpm",
                   "taken as errors").t_s == pytest.approx(6.02)
    assert warning(rec, "/vibrator/speed", "1 speed sample(s) timed more than 60 s outside")
    assert warning(rec, "/pass/event", "1 pass event(s) timed more than 60 s outside the "
                   "file's data (0 to 15.0", "s) ignored")
    assert [m.pass_no for m in rec.pass_markers] == [1, 1]
    assert np.count_nonzero(np.isnan(rec.speed.rpm)) == 3
    assert np.nanmax(rec.speed.rpm) < 6000 and np.nanmin(rec.speed.rpm) >= 0
    if encoding == "protobuf":  # the whole chain keeps the pass
        fr, pa = analyzed(bounded, path)
        assert_k1_near_truth(pa)


def test_declared_sensor_ranges_and_rpm_max_set_the_bounds(bounded, tmp_path, messages):
    msgs = copy.deepcopy(messages[0])
    drum = on(msgs, "/drum/accel")
    drum[60][1]["samples"][5] = 300.0  # beyond a 200 m/s^2 sensor
    drum[61][1]["samples"][5] = 150.0  # within it: a real value
    on(msgs, "/vibrator/speed")[350][1]["rpm"] = 3400.0  # beyond 1.1 x rpm_max
    meta = {**messages[1], "drum_range_mps2": "200", "rpm_max": "3000"}
    path = cp.write_raw(tmp_path / "ranged.mcap", msgs, metadata=meta)
    rec = read_ok(bounded(pio.read, path), path)
    ch = rec.channels["drum_accel"]
    assert np.count_nonzero(ch.flags & FLAG_ABSURD) == 1
    assert 150.0 in ch.values
    warning(rec, "drum_accel", "beyond the sensor's range, drum_range_mps2 = 200 m/s^2")
    warning(rec, "/vibrator/speed", "3400 rpm", "beyond the declared rpm_max = 3000 rpm")


def test_absurd_values_in_a_csv_export_are_masked_too(bounded, tmp_path):
    from pipeline.io.machine_file import machine_toml_text
    from pipeline.model import Machine

    rows = ["time_s,drum_accel_mps2,frame_front_accel_mps2,vibrator_rpm"]
    rows += [f"{i / 1000:.3f},{np.sin(i / 7):.4f},0.5,{2000 if i % 20 == 0 else ''}"
             for i in range(400)]
    rows[101] = "0.100,1e300,0.5,2000"
    rows[201] = "0.200,0.1,inf,-3000"
    path = tmp_path / "absurd.csv"
    path.write_text("\n".join(rows) + "\n")
    (tmp_path / "absurd.machine.toml").write_text(machine_toml_text(Machine.paper()))
    rec = read_ok(bounded(pio.read, path), path)
    assert np.flatnonzero(rec.channels["drum_accel"].flags & FLAG_ABSURD).tolist() == [100]
    assert np.flatnonzero(rec.channels["frame_front_accel"].flags & FLAG_ABSURD).tolist() == [200]
    warning(rec, "drum_accel", "absurd sample(s) masked", "inf m/s^2")
    warning(rec, "/vibrator/speed", "negative speed sample(s) masked")


# -- 2. two publishers of one topic ---------------------------------------------------------
def _second_drum(messages, transform):
    msgs = copy.deepcopy(messages[0])
    extra = []
    for m in on(msgs, "/drum/accel"):
        p = dict(m[1], samples=transform(m[1]["samples"]))
        extra.append([m[0], p, m[2], 1])
    return sorted(msgs + extra, key=lambda m: m[2])


def test_conflicting_publishers_are_named_and_refused(bounded, tmp_path, messages):
    msgs = _second_drum(messages, lambda s: [0.5 * x for x in s])
    path = cp.write_raw(tmp_path / "two_drums.mcap", msgs, metadata=messages[1])
    rec = read_ok(bounded(pio.read, path), path)
    w = warning(rec, "drum_accel", "MCAP channels", "both publish /drum/accel and disagree",
                "block(s) with the same counter and time", "refused")
    assert w.t_s == pytest.approx(0.0)
    assert "to 2025-06-15T15:06:55" in str(w)
    ch = rec.channels["drum_accel"]
    assert np.mean(ch.flags & FLAG_CONFLICT != 0) > 0.95
    fr, pa = analyzed(bounded, path)
    assert pa.result.status == "bad_data"
    assert "two publishers of the channel disagree" in pa.result.message
    assert np.isnan(pa.result.row["k1_n_per_m"])


def test_identical_publishers_are_one(bounded, tmp_path, messages):
    path = cp.write_raw(tmp_path / "copies.mcap", _second_drum(messages, list),
                        metadata=messages[1])
    rec = read_ok(bounded(pio.read, path), path)
    assert not any("disagree" in str(w) for w in rec.warnings)
    warning(rec, "drum_accel", "duplicate block(s) (same seq, time and samples) dropped")
    fr, pa = analyzed(bounded, path)
    assert_k1_near_truth(pa)


# -- 4. the clock jumps; channels without a counter follow the counted ones -----------------
def test_clock_jump_back_corrects_speed_and_pass_events(bounded, tmp_path, messages):
    msgs = copy.deepcopy(messages[0])
    jump = cp.T0_NS + 8 * 10**9  # inside the pass (1.5 s to 14.5 s)
    for m in msgs:
        key = "t0_ns" if "t0_ns" in m[1] else "t_ns"
        if m[1][key] >= jump:
            m[1][key] -= HOUR_NS
            m[2] -= HOUR_NS
    n_after = sum(1 for m in on(messages[0], "/vibrator/speed") if m[1]["t_ns"] >= jump)
    path = cp.write_raw(tmp_path / "jump.mcap", msgs, metadata=messages[1])
    rec = read_ok(bounded(pio.read, path), path)
    w = warning(rec, "/vibrator/speed", "clock stepped back 3600.000 s",
                f"the same correction applied to the {n_after} speed sample(s) after it")
    assert w.t_s == pytest.approx(8.0, abs=0.05)
    warning(rec, "/pass/event", "clock stepped back 3600.000 s", "1 pass event(s)")
    assert not any("outside the accelerometer data" in str(w) for w in rec.warnings)
    assert [(m.t_s, m.event) for m in rec.pass_markers] == [(1.5, "start"), (14.5, "end")]
    truth = [(m[1]["t_ns"] - rec.t0_ns) / 1e9 for m in on(messages[0], "/vibrator/speed")]
    assert np.allclose(rec.speed.t_s, truth, rtol=0, atol=1e-9)  # every sample at its time
    fr, pa = analyzed(bounded, path)
    assert not pa.window.incomplete
    assert_k1_near_truth(pa)


def test_drum_clock_in_2262_is_placed_by_its_counter(bounded, tmp_path, messages):
    msgs = copy.deepcopy(messages[0])
    far = 2**63 - 30 * 10**9 - cp.T0_NS  # the drum's clock reads 2262
    for m in on(msgs, "/drum/accel"):
        m[1]["t0_ns"] += far
    path = cp.write_raw(tmp_path / "y2262.mcap", msgs, metadata=messages[1])
    rec = read_ok(bounded(pio.read, path), path)
    warning(rec, "drum_accel", "clock reads 2262-04-11", "placed by that counter")
    assert rec.channels["drum_accel"].t0_s == 0.0
    fr, pa = analyzed(bounded, path)
    assert_k1_near_truth(pa)


# -- 5. no raw library warnings on stderr ---------------------------------------------------
def test_hostile_inputs_leave_no_raw_runtime_warnings(tmp_path, messages):
    inputs = tmp_path / "in"
    inputs.mkdir()
    cp.write_raw(inputs / "absurd.mcap", _absurd(messages), metadata=messages[1],
                 encoding="protobuf")
    cp.write_raw(inputs / "two_drums.mcap",
                 _second_drum(messages, lambda s: [0.5 * x for x in s]), metadata=messages[1])
    proc = subprocess.run([sys.executable, "-W", "default", "-m", "pipeline", "analyze",
                           str(inputs), "--out", str(tmp_path / "out"), "--quiet"],
                          cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "RuntimeWarning" not in proc.stderr and "Warning:" not in proc.stderr, proc.stderr


def test_a_stage_warning_becomes_a_pipeline_warning(tmp_path, messages, monkeypatch):
    from pipeline import spectral

    real = spectral.indicators

    def noisy(*args, **kwargs):
        np.log(np.zeros(1))  # "divide by zero encountered in log"
        return real(*args, **kwargs)

    monkeypatch.setattr(spectral, "indicators", noisy)
    path = cp.write_raw(tmp_path / "sim.mcap", messages[0], metadata=messages[1])
    fr = analyze_file(str(path))
    (w,) = [w for w in fr.warnings if "computation met" in w]
    assert w.startswith("sim.mcap: pass 1 (t=1.500..14.500 s, 2025-06-15T15:06:41.500000Z)")
    # the cause in words; no library message, no code path
    assert "divisions by zero once" in w and "encountered" not in w and ".py" not in w
    assert fr.passes[0].result.status == "ok"

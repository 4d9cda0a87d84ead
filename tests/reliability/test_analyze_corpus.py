"""The corpus through the per-file task :func:`pipeline.chain.analyze_file`.

A log that cannot be read gives status ``failed`` with a reason naming the file;
a readable damaged log is analyzed. The channel cases use a short simulated
one-pass log (``k1 = 2e7 N/m``, ``omega_op = 264 rad/s``): no drum channel means
no ``k1``; no frame channels means a reduced, drum-only analysis; no speed
pickup means the excitation comes from the drum signal alone.
"""

from __future__ import annotations

import dataclasses
import math
import struct

import numpy as np
import pytest

from pipeline.chain import analyze_file
from pipeline.io.csv.writer import write_csv
from pipeline.io.mcap.writer import write_mcap
from pipeline.recording import ACCEL_CHANNELS
from pipeline.simulate.profiles import PassSpec
from pipeline.simulate.run import simulate_run
from pipeline.simulate.samples import paper_damped
from pipeline.simulate.sensors import SensorSpec

from . import corpus as cp

K1_TRUE = 2.0e7
OMEGA_OP = 264.0
#: Bound against hangs for the whole chain on one short log (s).
ANALYZE_BOUND_S = 120.0
DRUM, FRONT, REAR = ACCEL_CHANNELS


@pytest.fixture(scope="module")
def simulated():
    rec, _ = simulate_run(paper_damped(),
                          [PassSpec(K1_TRUE, 0.15, OMEGA_OP, idle_before_s=2.0, run_up_s=3.0,
                                    steady_s=6.0)],
                          SensorSpec(), seed=909, t0_ns=cp.T0_NS, tail_idle_s=1.0,
                          source="sim.mcap")
    return rec


def analyze(bounded, path, machine_file=None):
    # the passes keep their excitation (the tests look at it)
    out = bounded(analyze_file, str(path), machine_file, True, timeout_s=ANALYZE_BOUND_S)
    assert not out.raised, f"analyze_file raised {out.error_type}: {out.error_text}"
    return out.value


def only_passes_ok(fr):
    assert fr.status == "read", fr.reason
    assert fr.passes, "no pass found"
    return fr.passes


def assert_k1_near_truth(pa, rel=0.2):
    k1 = pa.result.row["k1_n_per_m"]
    assert pa.result.status == "ok", pa.result.message
    assert math.isfinite(k1) and abs(k1 / K1_TRUE - 1) < rel, k1


# -- inputs that cannot be read: failed, with the file named --------------------------------
def _unreadable(folder):
    yield "empty.mcap", b""
    yield "garbage.mcap", b"not an MCAP file\n" * 30
    good = cp.good_mcap(folder / "good.mcap").read_bytes()
    yield "cut_header.mcap", good[:20]
    meta = {**cp.synthetic().machine.to_mapping(), "k2_n_per_m": "stiff"}
    yield "bad_meta.mcap", cp.write_raw(folder / "m.mcap", cp.contract_messages(),
                                        metadata=meta).read_bytes()
    yield "noacc.csv", b"time_s,vibrator_rpm\n0.0,1000\n0.001,1000\n"


def test_unreadable_inputs_fail_with_the_file_named(bounded, tmp_path):
    for name, data in list(_unreadable(tmp_path)):
        path = tmp_path / name
        path.write_bytes(data)
        fr = analyze(bounded, path)
        assert fr.status == "failed", name
        assert name in fr.reason, fr.reason
        assert "Traceback" not in fr.reason and "unexpected" not in fr.reason, fr.reason


def test_broken_machine_file_fails_with_its_name(bounded, tmp_path, simulated):
    path = tmp_path / "run.csv"
    write_csv(path, dataclasses.replace(simulated, source="run.csv"), machine_file=False)
    (tmp_path / "run.machine.toml").write_text("[machine\nm1_kg = 2000\n")
    fr = analyze(bounded, path)
    assert fr.status == "failed" and "run.machine.toml" in fr.reason
    assert "TOML syntax error" in fr.reason


# -- damaged but readable: analyzed ---------------------------------------------------------
def test_whole_log_is_analyzed(bounded, tmp_path, simulated):
    path = tmp_path / "sim.mcap"
    write_mcap(path, simulated)
    (pa,) = only_passes_ok(analyze(bounded, path))
    assert_k1_near_truth(pa)


def test_corrupt_first_chunk_leaves_the_pass_analyzed(bounded, tmp_path, simulated):
    path = tmp_path / "sim.mcap"
    write_mcap(path, simulated, compression="none", chunk_size=32 * 1024)
    data = bytearray(path.read_bytes())
    # Damage the first chunk (it also defines the schemas and channels): the idle
    # time before the pass marker at 1.5 s.
    off = cp.record_offsets(bytes(data), cp.CHUNK)[0][0]
    assert struct.unpack_from("<Q", data, off + 9 + 8)[0] < cp.T0_NS + 1_500_000_000
    data[off + 200] ^= 0xFF
    bad = tmp_path / "damaged.mcap"
    bad.write_bytes(bytes(data))
    fr = analyze(bounded, bad)
    assert any("skipped" in w and "damaged.mcap" in w for w in fr.warnings)
    (pa,) = only_passes_ok(fr)
    assert_k1_near_truth(pa)


# -- missing channels ------------------------------------------------------------------------
def _without(simulated, tmp_path, name, drop=(), speed=True):
    rec = dataclasses.replace(simulated, channels={n: c for n, c in simulated.channels.items()
                                                   if n not in drop},
                              speed=simulated.speed if speed else None)
    path = tmp_path / name
    write_mcap(path, rec)
    return path


def test_no_drum_channel_gives_no_k1(bounded, tmp_path, simulated):
    fr = analyze(bounded, _without(simulated, tmp_path, "nodrum.mcap", drop=(DRUM,)))
    assert fr.status == "read"
    assert any("/drum/accel" in w and "missing channel" in w for w in fr.warnings)
    for pa in fr.passes:
        assert pa.result.status != "ok"
        assert math.isnan(pa.result.row["k1_n_per_m"])
        assert "drum_accel" in pa.result.message and "missing" in pa.result.message


def test_no_frame_channels_is_a_reduced_drum_only_analysis(bounded, tmp_path, simulated):
    fr = analyze(bounded, _without(simulated, tmp_path, "noframes.mcap", drop=(FRONT, REAR)))
    (pa,) = only_passes_ok(fr)
    assert pa.quality.reduced and pa.quality.drum_only
    assert set(pa.quality.missing_channels) == {FRONT, REAR}
    assert_k1_near_truth(pa)  # k1 comes from the drum alone
    # the table says so, and the run's warnings say why
    assert pa.result.row["sensors"] == "drum_only"
    assert any(f"pass {pa.window.index}: drum-only analysis" in w and FRONT in w and REAR in w
               for w in pa.result.warnings)
    for key in ("ax_op_mm", "aphi_op_rad", "isolation_pct"):
        assert math.isnan(pa.result.row[key])  # no chassis figure without a chassis sensor


def test_no_speed_channel_tracks_the_drum_signal(bounded, tmp_path, simulated):
    fr = analyze(bounded, _without(simulated, tmp_path, "nospeed.mcap", speed=False))
    assert any("/vibrator/speed" in w and "missing channel" in w for w in fr.warnings)
    (pa,) = only_passes_ok(fr)
    exc = pa.excitation
    w = pa.window
    steady = (exc.t_s > w.steady[0] + 1.0) & (exc.t_s < w.steady[1] - 1.0) if w.steady else (
        exc.vibrating)
    assert steady.any()
    # The operating speed is known to the simulation: the drum alone finds it.
    assert np.median(exc.omega_rad_s[steady]) == pytest.approx(OMEGA_OP, rel=0.01)
    assert_k1_near_truth(pa)

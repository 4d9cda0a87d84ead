"""Joining a logger's rotated files (pipeline.io.join), their headers
(pipeline.io.mcap.probe) and their grouping into recordings (pipeline.rotation)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from pipeline.io.join import join_recordings
from pipeline.io.mcap.probe import probe
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine
from pipeline.recording import (
    FLAG_DROPPED,
    FLAG_NAN,
    AmplitudeSeries,
    Channel,
    GnssSeries,
    PassMarker,
    Recording,
    SpeedSeries,
)
from pipeline.rotation import Unit, bag_order, group_inputs
from pipeline.segment import split_passes

T0_NS = 1_780_300_800_000_000_000
RATE_HZ = 1000.0


def _part(source: str, t0_s: float, n: int, t_zero_s: float = 0.0, **more) -> Recording:
    """A file of ``n`` drum samples from ``t0_s`` (s after ``T0_NS``), its
    times counted from ``t_zero_s``; samples hold their global index."""
    first = round(t0_s * RATE_HZ)
    values = np.arange(first, first + n, dtype=np.float32)
    ch = Channel("drum_accel", t0_s - t_zero_s, RATE_HZ, values,
                 np.broadcast_to(np.uint8(0), (n,)))
    rec = Recording(source=source, path=source, sha256=source, format="mcap",
                    t0_ns=T0_NS + round(t_zero_s * 1e9), machine=None, machine_source="",
                    channels={"drum_accel": ch}, speed=None)
    for k, v in more.items():
        setattr(rec, k, v)
    return rec


def test_contiguous_files_join_sample_for_sample():
    a, b = _part("a.mcap", 0.0, 1000), _part("b.mcap", 1.0, 500, t_zero_s=1.0)
    rec = join_recordings([a, b], "digest")
    ch = rec.channels["drum_accel"]
    assert (rec.source, rec.sha256, rec.t0_ns) == ("a.mcap", "digest", T0_NS)
    assert np.array_equal(ch.values, np.arange(1500, dtype=np.float32))
    assert ch.flags.strides == (0,) and not ch.flags.any()  # still compact: nothing flagged
    assert a.channels == {} and b.channels == {}  # moved out: one copy held
    assert not rec.warnings


def test_a_gap_between_files_is_dropped_samples_not_interpolated():
    a, b = _part("a.mcap", 0.0, 1000), _part("b.mcap", 1.25, 500, t_zero_s=1.25)
    rec = join_recordings([a, b], "d")
    ch = rec.channels["drum_accel"]
    assert len(ch) == 1750
    gap = slice(1000, 1250)
    assert np.all(ch.flags[gap] == FLAG_DROPPED) and np.all(np.isnan(ch.values[gap]))
    assert not ch.flags[:1000].any() and not ch.flags[1250:].any()
    assert ch.values[1250] == 1250.0
    (w,) = rec.warnings
    assert "250 sample(s) (0.250 s) missing between a.mcap and b.mcap" in str(w)
    assert w.channel == "drum_accel" and w.t_s == pytest.approx(1.0)


def test_samples_written_into_both_files_are_kept_once():
    a, b = _part("a.mcap", 0.0, 1000), _part("b.mcap", 0.99, 500, t_zero_s=0.99)
    rec = join_recordings([a, b], "d")
    ch = rec.channels["drum_accel"]
    assert np.array_equal(ch.values, np.arange(1490, dtype=np.float32))
    assert "10 sample(s) of b.mcap overlap the file before" in str(rec.warnings[0])


def test_flags_and_other_rates_survive_the_join():
    a = _part("a.mcap", 0.0, 100)
    flags = np.zeros(100, np.uint8)
    flags[5] = FLAG_NAN
    a.channels["drum_accel"] = dataclasses.replace(a.channels["drum_accel"], flags=flags)
    b = _part("b.mcap", 0.1, 100, t_zero_s=0.1)
    b.channels["drum_accel"] = dataclasses.replace(b.channels["drum_accel"], rate_hz=500.0)
    rec = join_recordings([a, b], "d")
    ch = rec.channels["drum_accel"]
    assert len(ch) == 100 and ch.flags[5] == FLAG_NAN
    assert "at 500 Hz in b.mcap, at 1000 Hz in the files before" in str(rec.warnings[0])


def test_series_markers_and_warnings_join_in_time_order():
    a = _part("a.mcap", 0.0, 2000, speed=SpeedSeries(np.array([0.5, 1.5]), np.array([1, 2.0])),
              pass_markers=[PassMarker(1.0, 1, "start")], phase_pulse_t_s=np.array([1.9]),
              amplitude=AmplitudeSeries(np.array([0.0]), np.array([2.0])),
              gnss=GnssSeries(*(np.array([1.0]) for _ in range(5)), np.array([True])))
    a.warn("a problem", "drum_accel", 1.5)
    b = _part("b.mcap", 2.0, 1000, t_zero_s=2.0,
              speed=SpeedSeries(np.array([-0.5, 0.5]), np.array([2.0, 3.0])),
              pass_markers=[PassMarker(0.5, 1, "end")], phase_pulse_t_s=np.array([0.1]),
              amplitude=AmplitudeSeries(np.array([0.0]), np.array([1.0])),
              gnss=GnssSeries(*(np.array([0.2]) for _ in range(5)), np.array([True])))
    b.warn("b problem", None, 0.25)
    rec = join_recordings([a, b], "d")
    # the speed sample timed before the end of a.mcap's (1.5 s) is a repeat: kept once
    assert rec.speed.t_s.tolist() == [0.5, 1.5, 2.5] and rec.speed.rpm.tolist() == [1, 2, 3]
    assert [(m.t_s, m.event) for m in rec.pass_markers] == [(1.0, "start"), (2.5, "end")]
    assert rec.phase_pulse_t_s.tolist() == pytest.approx([1.9, 2.1])
    assert rec.amplitude.t_s.tolist() == [0.0, 2.0] and rec.gnss.t_s.tolist() == [1.0, 2.2]
    assert [(w.file, w.t_s) for w in rec.warnings[:2]] == [("a.mcap", 1.5), ("b.mcap", 2.25)]
    assert "1 speed sample(s) of b.mcap" in str(rec.warnings[2])


def test_a_pass_cut_by_the_rotation_is_one_pass():
    a = _part("a.mcap", 0.0, 20_000, pass_markers=[PassMarker(2.0, 1, "start")])
    b = _part("b.mcap", 20.0, 20_000, t_zero_s=20.0,
              pass_markers=[PassMarker(10.0, 1, "end")])
    (p,) = split_passes(join_recordings([a, b], "d"))
    assert (p.t_start_s, p.t_end_s, p.incomplete) == (2.0, 30.0, False)


def _machine(**changes) -> Machine:
    return dataclasses.replace(Machine.paper(), **changes)


def _log(path, t0_s: float, seconds: float, machine: Machine, **options):
    n = round(seconds * RATE_HZ)
    rec = _part(path.name, t0_s, n, t_zero_s=t0_s, machine=machine,
                speed=SpeedSeries(np.arange(0.0, seconds, 0.1), np.full(round(seconds * 10), 0.0)))
    write_mcap(path, rec, **options)
    return path


def test_the_header_gives_machine_and_span_with_or_without_a_summary(tmp_path):
    m = _machine(machine_id="r1")
    whole = probe(_log(tmp_path / "a.mcap", 10.0, 5.0, m))
    bare = probe(_log(tmp_path / "b.mcap", 10.0, 5.0, m, summary=False, chunked=False))
    assert whole.machine == bare.machine and whole.machine_id == "r1"
    assert (whole.first_ns, whole.last_ns) == (bare.first_ns, bare.last_ns)
    assert whole.first_ns == T0_NS + 10 * 10**9 and whole.last_ns == T0_NS + 15 * 10**9
    (tmp_path / "c.mcap").write_bytes(b"not a log")
    assert probe(tmp_path / "c.mcap") is None


def test_files_are_grouped_by_machine_gap_and_bag(tmp_path):
    m, other = _machine(machine_id="r1"), _machine(machine_id="r2")
    paths = [_log(tmp_path / "a.mcap", 0.0, 5.0, m), _log(tmp_path / "b.mcap", 5.0, 5.0, m),
             _log(tmp_path / "c.mcap", 17.0, 5.0, m),  # 7 s after b: its own
             _log(tmp_path / "d.mcap", 22.0, 5.0, other)]  # right after c, another machine
    bag = tmp_path / "bag"
    bag.mkdir()
    paths += [_log(bag / "x_10.mcap", 105.0, 5.0, m), _log(bag / "x_9.mcap", 100.0, 5.0, m)]
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 5\n")
    paths = [str(p) for p in paths]
    units = group_inputs(paths, [f"sha{i}" for i in range(len(paths))])
    assert [[p.rsplit("/", 1)[1] for p in u.paths] for u in units] == [
        ["a.mcap", "b.mcap"], ["c.mcap"], ["d.mcap"], ["x_9.mcap", "x_10.mcap"]]
    assert "7.0 s after the last of b.mcap" in units[1].apart[0]
    assert units[2].apart[0].startswith("d.mcap: it follows c.mcap")
    assert "machine_id r1 against r2" in units[2].apart[0]
    assert units[0].sha256 != Unit(units[0].paths[:1], units[0].sha256s[:1]).sha256
    assert bag_order(bag) == []  # no list in the metadata: the files' index orders them


_PEAK_SCRIPT = textwrap.dedent("""
    import numpy as np
    from pipeline.io.join import join_recordings
    from pipeline.recording import Channel, Recording

    def status(key):
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key):
                    return int(line.split()[1]) * 1024

    n = 8_000_000  # per file: 32 MB of float32; four files, 128 MB
    parts = []
    for k in range(4):
        v = np.random.default_rng(k).normal(0, 1, n).astype(np.float32)
        ch = Channel("drum_accel", k * n / 1000.0, 1000.0, v, np.broadcast_to(np.uint8(0), (n,)))
        parts.append(Recording(f"p{k}.mcap", "", "", "mcap", 0, None, "", {"drum_accel": ch},
                               None))
        del v, ch
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")  # restart the peak (VmHWM) from here
    before = status("VmRSS")
    rec = join_recordings(parts, "d")
    print(status("VmHWM") - before, rec.channels["drum_accel"].values.nbytes)
""")


@pytest.mark.skipif(not Path("/proc/self/clear_refs").exists(), reason="Linux peak RSS")
def test_joining_does_not_hold_two_copies_of_the_recording():
    """The peak memory added while four files are joined stays near one file's
    samples (each file's are freed once copied), far from the recording's."""
    out = subprocess.run([sys.executable, "-c", _PEAK_SCRIPT], capture_output=True, text=True,
                         check=True, timeout=120, cwd=Path(__file__).resolve().parents[2])
    rise, joined = (int(x) for x in out.stdout.split())
    print(f"\npeak rise {rise / 2**20:.0f} MB joining {joined / 2**20:.0f} MB")
    assert rise < 0.4 * joined, (rise / 2**20, joined / 2**20)

"""Regenerate the sample logs of ``data_samples/``, bit for bit.

``python -m pipeline.simulate.samples OUTDIR`` (``make samples``) writes every
log with its ``<stem>.truth.json`` and the machine files under
``OUTDIR/machines/`` (except ``paper.machine.toml``, which is maintained by
hand). Fixed seeds, fixed epoch times, no network and no generation time in
any file: the same code gives the same bytes.
"""

from __future__ import annotations

import argparse
import io
import json
import struct
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader

from ..io.atomic import atomic_open
from ..io.csv.writer import write_csv
from ..io.machine_file import write_machine_toml
from ..io.mcap.writer import DEFAULT_CHUNK_SIZE, write_mcap
from ..io.truth import truth_path, write_truth
from ..maps.projection import to_wgs84
from ..model import Machine
from ..recording import ACCEL_TOPICS
from .lot import LotSpec
from .lot_run import lot_machine, simulate_lot
from .lot_soil import SoilSpec, spot_tests
from .profiles import PassSpec
from .run import simulate_run
from .sensors import SensorSpec
from .soil import Gradient, SoftSpot

#: 2026-06-01T08:00:00Z, the first sample of the first sample log (ns).
EPOCH_NS = 1_780_300_800_000_000_000
HOUR_NS = 3_600_000_000_000
TWO_PI = 6.283185307179586
#: Mount and tyre damping given to the paper's (undamped) machine, so that the
#: chassis modes decay between passes instead of ringing forever (N s/m).
PAPER_C2_C3_NS_PER_M = 1.0e4


def paper_damped() -> Machine:
    """The paper's machine with ``c2 = c3 = 1e4`` N s/m."""
    p = Machine.paper()
    return Machine(**{**p.__dict__, "c2_ns_per_m": PAPER_C2_C3_NS_PER_M,
                      "c3_ns_per_m": PAPER_C2_C3_NS_PER_M,
                      "machine_id": "bratu-case-study-damped"})


def heavy_roller() -> Machine:
    """A heavier single-drum roller: 4.5 t drum, 6 t chassis, 1.5 t traction group."""
    return Machine.from_physical(
        m1_kg=4500.0, chassis_kg=6000.0, traction_kg=1500.0, chassis_j_kgm2=12000.0,
        k2_n_per_m=2.4e6, k3_n_per_m=3.0e6, a_m=1.5, b_m=1.6, m0r_kgm=4.5,
        c2_ns_per_m=2.0e4, c3_ns_per_m=2.0e4, machine_id="heavy-roller-sim")


@dataclass(frozen=True)
class Sample:
    """One sample log: how to simulate it and how to write it."""

    stem: str
    build: Callable[[], tuple]  # -> (recording, truth)
    write: Callable[[Path, object, dict], dict]  # (path, recording, truth) -> truth


# -- the logs -------------------------------------------------------------------
def _paper_run():
    passes = [PassSpec(k1, z, 264.0, idle_before_s=3.0, run_up_s=4.0, steady_s=12.0)
              for k1, z in ((1e7, 0.18), (2e7, 0.16), (4e7, 0.14), (6e7, 0.12))]
    sensors = SensorSpec(dropped_blocks=(("frame_rear_accel", 52.35),),
                         nan_samples=(("drum_accel", 31.005), ("drum_accel", 74.5)))
    return simulate_run(paper_damped(), passes, sensors, seed=101, t0_ns=EPOCH_NS,
                        source="paper_compaction_run.mcap")


def _heavy():
    passes = [PassSpec(k1, 0.15, TWO_PI * 30.0, idle_before_s=3.0, run_up_s=4.0,
                       steady_s=10.0, run_down_s=3.5) for k1 in (2e7, 4e7, 8e7)]
    sensors = SensorSpec(accel_rate_hz=2000.0, engine_rpm=1900.0,
                         accel_noise_mps2=(0.08, 0.03, 0.03),
                         engine_tone_mps2=(0.0, 0.6, 0.35), speed_rate_hz=20.0,
                         speed_lag_s=0.045, block_samples=200)
    return simulate_run(heavy_roller(), passes, sensors, seed=202,
                        t0_ns=EPOCH_NS + 2 * HOUR_NS, source="heavy_roller.mcap")


def _csv():
    passes = [PassSpec(k1, 0.15, TWO_PI * 35.0, idle_before_s=3.0, run_up_s=4.0,
                       steady_s=12.0) for k1 in (1.5e7, 3e7)]
    return simulate_run(paper_damped(), passes, SensorSpec(speed_rate_hz=25.0), seed=303,
                        t0_ns=EPOCH_NS + 4 * HOUR_NS, source="csv_export.csv")


def _power_loss():
    passes = [PassSpec(k1, 0.15, 264.0, idle_before_s=3.0, run_up_s=4.0, steady_s=12.0)
              for k1 in (2e7, 3e7)]
    return simulate_run(paper_damped(), passes, SensorSpec(), seed=404,
                        t0_ns=EPOCH_NS + 5 * HOUR_NS, source="power_loss.mcap")


def _liftoff():
    # unilateral soil: the stiff pass's dynamic soil force exceeds the static load
    passes = [PassSpec(k1, 0.15, 264.0, idle_before_s=3.0, run_up_s=4.0, steady_s=8.0)
              for k1 in (1e7, 6e7)]
    return simulate_run(paper_damped(), passes, SensorSpec(), seed=505,
                        t0_ns=EPOCH_NS + 6 * HOUR_NS, contact="unilateral",
                        source="liftoff.mcap")


def _low_speed():
    # omega_op = 2 pi 18 Hz = 113 rad/s, below omega_n3 = 143 rad/s at k1 = 4e7
    passes = [PassSpec(4e7, 0.15, TWO_PI * 18.0, idle_before_s=3.0, run_up_s=3.0,
                       steady_s=12.0)]
    return simulate_run(paper_damped(), passes, SensorSpec(), seed=606,
                        t0_ns=EPOCH_NS + 7 * HOUR_NS, source="low_speed.mcap")


def _phase_pulse_run():
    # the pulse at top dead centre, logged 0.2 ms late, both declared; pass 2 is
    # marked inside its steady part: no sweep in it, only the pulse
    m = Machine(**{**paper_damped().__dict__, "phase_ref_rad": TWO_PI / 4,
                   "phase_pulse_delay_s": 2.0e-4})
    passes = [PassSpec(2e7, 0.16, 264.0, idle_before_s=3.0, run_up_s=4.0, steady_s=8.0),
              PassSpec(3e7, 0.15, 264.0, idle_before_s=3.0, run_up_s=3.0, steady_s=12.0,
                       marked_span="steady"),
              PassSpec(4e7, 0.14, 264.0, idle_before_s=3.0, run_up_s=4.0, steady_s=8.0)]
    sensors = SensorSpec(phase_pulse=True, phase_pulse_jitter_s=1.0e-5)
    return simulate_run(m, passes, sensors, seed=707, t0_ns=EPOCH_NS + 8 * HOUR_NS,
                        source="phase_pulse_run.mcap")


def _soft_spot():
    # 4 km/h; pass 1: a 3 m soft spot at -40 % (0.5 m edges) in the middle of its
    # steady part; pass 2: k1 from -15 % at the run-up start to +15 % at the run-down end
    v = 4.0 / 3.6
    spot = SoftSpot(0.4, 3.0, v * (3.0 + 6.0), v, edge_m=0.5)
    grad = Gradient(0.85, 1.15, 0.0, v * 18.0, v)
    passes = [PassSpec(k1, 0.15, 264.0, idle_before_s=3.0, run_up_s=3.0, steady_s=12.0,
                       k1_factor=f, travel_speed_m_s=v)
              for k1, f in ((2.5e7, spot), (3e7, grad))]
    return simulate_run(paper_damped(), passes, SensorSpec(), seed=808,
                        t0_ns=EPOCH_NS + 9 * HOUR_NS, source="soft_spot.mcap")


def _small_lot():
    # 3 lanes of 15 m, 3 passes each (forward, reverse, forward; the lane changes
    # in the approaches), RTK fixes with one float and one lost episode; 16 spot
    # tests (plate, LWD) from the soil after the last pass, in the truth
    spec = LotSpec(lanes=3, lane_length_m=15.0, passes_per_lane=3, approach_m=9.0,
                   lane_change_m=4.0, speed_range_m_s=(3.0 / 3.6, 6.0 / 3.6), float_episodes=1,
                   float_s=4.0, lost_episodes=1, lost_s=2.5)
    rec, truth, lot = simulate_lot(lot_machine(paper_damped(), spec), spec,
                                 SoilSpec(k1_plateau_n_per_m=2.6e7),
                                 SensorSpec(accel_rate_hz=500.0), seed=1010,
                                 t0_ns=EPOCH_NS + 10 * HOUR_NS, source="small_lot.mcap")
    spots = spot_tests(lot.spec, lot.field, lot.vib_polygons,
                       np.random.Generator(np.random.PCG64(1011)), per_type=8)
    lat, lon = to_wgs84(spec.epsg, spots["easting_m"], spots["northing_m"])
    truth["map"]["spot_tests"] = {"latitude_deg": lat, "longitude_deg": lon, **spots}
    return rec, truth


# -- writers -----------------------------------------------------------------------
_MCAP_DEFAULTS = {"encoding": "json", "compression": "zstd", "chunked": True, "summary": True,
                  "pass_markers": True, "block_samples": 100, "chunk_size": DEFAULT_CHUNK_SIZE}


def _mcap_writer(**options) -> Callable[[Path, object, dict], dict]:
    options = {**_MCAP_DEFAULTS, **options}

    def write(path: Path, rec, truth: dict) -> dict:
        write_mcap(path, rec, **options)
        return {**truth, "file_format": {"format": "mcap", **options}}
    return write


def _csv_writer(path: Path, rec, truth: dict) -> dict:
    write_csv(path, rec, machine_file=True)
    return {**truth, "file_format": {"format": "csv", "machine_file": path.stem + ".machine.toml"}}


def _complete_until_s(data: bytes, t0_ns: int) -> float:
    """End of the data every accelerometer still has, read by the official reader.

    The last complete block of each channel before the cut; the earliest of
    those ends (s from the first sample).
    """
    ends: dict[str, float] = {}
    reader = NonSeekingReader(io.BytesIO(data))
    try:
        for _, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic in ACCEL_TOPICS:
                if channel.message_encoding != "json":
                    raise ValueError(f"cut logs are written as JSON, not {channel.message_encoding}")
                block = json.loads(message.data)
                ends[channel.topic] = ((block["t0_ns"] - t0_ns) / 1e9
                                       + len(block["samples"]) / block["rate_hz"])
    except (EndOfFile, struct.error):
        pass  # the cut: everything before it has been read
    return min(ends.values())


def _cut_writer(path: Path, rec, truth: dict) -> dict:
    """Write whole, then cut the bytes inside the chunk holding pass 2's mid-steady."""
    options = {**_MCAP_DEFAULTS, "compression": "lz4", "chunk_size": 64 * 1024}
    write_mcap(path, rec, **options)
    data = path.read_bytes()
    with open(path, "rb") as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    p2 = truth["passes"][1]
    steady0, steady1 = p2["steady_s"]
    target_ns = rec.t0_ns + round(0.5 * (steady0 + steady1) * 1e9)
    k = next(i for i, c in enumerate(chunks) if c.message_end_time >= target_ns)
    cut = chunks[k].chunk_start_offset + chunks[k].chunk_length // 2
    complete_until_s = _complete_until_s(data[:cut], rec.t0_ns)
    if not steady0 < complete_until_s < steady1:
        raise RuntimeError(f"{path.name}: cut at {complete_until_s} s is outside pass 2's "
                           f"steady part {steady0}-{steady1} s")
    with atomic_open(path, "wb") as fh:
        fh.write(data[:cut])
    passes = [dict(p) for p in truth["passes"]]
    passes[1].update(planned_t_end_s=passes[1]["t_end_s"], t_end_s=complete_until_s,
                     incomplete=True, expected_status="incomplete")
    passes[1]["run_down_s"] = None
    passes[1]["steady_s"] = [steady0, complete_until_s]
    return {**truth, "passes": passes, "complete_until_s": complete_until_s,
            "cut_at_byte": cut, "uncut_size_bytes": len(data), "duration_s": complete_until_s,
            "file_format": {"format": "mcap", **options, "truncated": True}}


SAMPLES = (
    Sample("paper_compaction_run", _paper_run,
           _mcap_writer(encoding="json", compression="zstd", pass_markers=True)),
    Sample("heavy_roller", _heavy,
           _mcap_writer(encoding="protobuf", compression="lz4", pass_markers=False,
                        block_samples=200)),
    Sample("csv_export", _csv, _csv_writer),
    Sample("power_loss", _power_loss, _cut_writer),
    Sample("liftoff", _liftoff,
           _mcap_writer(encoding="json", compression="zstd", pass_markers=True)),
    Sample("low_speed", _low_speed,
           _mcap_writer(encoding="protobuf", compression="none", chunked=False,
                        summary=False, pass_markers=True)),
    Sample("phase_pulse_run", _phase_pulse_run,
           _mcap_writer(encoding="protobuf", compression="zstd", pass_markers=True)),
    Sample("soft_spot", _soft_spot,
           _mcap_writer(encoding="json", compression="zstd", pass_markers=True)),
    Sample("small_lot", _small_lot,
           _mcap_writer(encoding="protobuf", compression="zstd", pass_markers=True)),
)
SAMPLE_NAMES = tuple(s.stem for s in SAMPLES)


def _suffix(sample: Sample) -> str:
    return ".csv" if sample.write is _csv_writer else ".mcap"


def sample_files(stem: str) -> list[str]:
    """File names one sample writes, relative to the output folder."""
    s = next(x for x in SAMPLES if x.stem == stem)
    names = [stem + _suffix(s), stem + ".truth.json"]
    if _suffix(s) == ".csv":
        names.append(stem + ".machine.toml")
    return names


def write_machines(outdir: Path) -> list[Path]:
    """The machine files of the simulated rollers, under ``outdir/machines``."""
    d = outdir / "machines"
    d.mkdir(parents=True, exist_ok=True)
    out = []
    for name, machine, header in (
        ("heavy_roller", heavy_roller(),
         "Simulated heavy single-drum roller of data_samples/heavy_roller.mcap.\n"
         "Physical inputs: drum m1 = 4500 kg, chassis m = 6000 kg, traction group\n"
         "m' = 1500 kg at b, chassis pitch inertia J = 12000 kg m^2:\n"
         "m2 = m + m', m3 = J + m' b^2, m23 = m' b. SI units."),
        ("paper_damped", paper_damped(),
         "The paper's case-study machine (paper.machine.toml) with mount and tyre\n"
         "damping c2 = c3 = 1e4 N s/m added, as simulated in the paper-machine\n"
         "sample logs so the chassis modes decay. SI units."),
    ):
        p = d / f"{name}.machine.toml"
        write_machine_toml(p, machine, header)
        out.append(p)
    return out


def generate(outdir: str | Path, only: tuple[str, ...] | None = None) -> list[Path]:
    """Write the samples (all, or those named in ``only``) into ``outdir``.

    Returns the paths written.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for s in SAMPLES:
        if only is not None and s.stem not in only:
            continue
        rec, truth = s.build()
        path = outdir / (s.stem + _suffix(s))
        truth = s.write(path, rec, {**truth, "source": path.name})
        write_truth(truth_path(path), truth)
        written += [outdir / n for n in sample_files(s.stem)]
    if only is None:
        written += write_machines(outdir)
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.simulate.samples",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("outdir", help="output folder (data_samples)")
    ap.add_argument("--only", nargs="+", choices=SAMPLE_NAMES, help="just these samples")
    args = ap.parse_args(argv)
    for p in generate(args.outdir, None if args.only is None else tuple(args.only)):
        print(f"{p.stat().st_size:>10d}  {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

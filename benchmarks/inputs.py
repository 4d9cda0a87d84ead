"""The benchmark's input logs, generated once and cached under ``benchmarks/inputs/``.

- ``hour.json.mcap``, ``hour.protobuf.mcap``: one simulated hour of the paper's
  (damped) machine, 100 passes on soil stiffening from 1e7 to 6e7 N/m, three
  accelerometers at 1 kHz, the speed pickup at 20 Hz, pass markers, zstd chunks;
- ``hour.csv`` (+ ``hour.machine.toml``): the CSV export of the same hour;
- ``ten_hours.protobuf.mcap``: ten hours, protobuf. Simulating ten hours would
  take minutes, so the simulated hour is repeated ten times end to end (samples,
  flags, speed samples and pass markers shifted by the hour's length) and
  written through the same MCAP writer, which numbers the blocks afresh: the
  log is continuous, ten times as long, with 1000 passes;
- ``lot_hour.protobuf.mcap`` and ``lot_hour_no_position.protobuf.mcap``: about
  an hour on a simulated lot with GNSS fixes, and the same log without them
  (the map's cost).

A file is regenerated only when it is missing; writes are atomic (the writers'),
so an interrupted run leaves no half file behind.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from pipeline.io.csv.writer import write_csv
from pipeline.io.mcap.writer import write_mcap
from pipeline.recording import PassMarker, Recording, SpeedSeries
from pipeline.simulate import PassSpec, SensorSpec, simulate_run
from pipeline.simulate.lot import LotSpec
from pipeline.simulate.lot_run import lot_machine, simulate_lot
from pipeline.simulate.lot_soil import SoilSpec
from pipeline.simulate.samples import EPOCH_NS, paper_damped

INPUTS_DIR = Path(__file__).resolve().parent / "inputs"
#: About a hundred passes an hour, as a site's logs have them (lanes of ~40 m at ~2 m/s).
N_PASSES = 100
#: Per pass: 8 s idle, 3 s run-up, 22 s steady, 3 s run-down = 36 s.
PASS_TIMING = {"idle_before_s": 8.0, "run_up_s": 3.0, "steady_s": 22.0, "run_down_s": 3.0}
OMEGA_OP_RAD_S = 264.0
SPEED_RATE_HZ = 20.0
SEED = 808
REPEATS_10H = 10
#: The 24-hour log (``--full`` only): the hour repeated 24 times.
REPEATS_24H = 24
MCAP_OPTIONS = {"compression": "zstd", "chunked": True, "summary": True, "pass_markers": True,
                "block_samples": 100}

FILES = {
    "hour_json": "hour.json.mcap",
    "hour_protobuf": "hour.protobuf.mcap",
    "hour_csv": "hour.csv",
    "ten_hours_protobuf": "ten_hours.protobuf.mcap",
}
#: Made only when asked for (``ensure_inputs(day=True)``): 600 MB and minutes to write.
DAY_FILE = ("day_protobuf", "day.protobuf.mcap")
#: The map's cost: an hour on a lot with GNSS position, and the same log without
#: it (``ensure_lot_inputs``; simulating the lot takes a few minutes, once).
LOT_FILES = {"lot_hour": "lot_hour.protobuf.mcap",
             "lot_hour_no_position": "lot_hour_no_position.protobuf.mcap"}
#: 8 lanes of 50 m, 6 passes each, back and forth at 2-6 km/h: about an hour.
LOT_LANES, LOT_PASSES_PER_LANE, LOT_SEED = 8, 6, 909


def hour_passes() -> list[PassSpec]:
    """``N_PASSES`` passes on soil stiffening geometrically from 1e7 to 6e7 N/m."""
    k1 = 1e7 * 6.0 ** (np.arange(N_PASSES) / (N_PASSES - 1))
    zeta = np.linspace(0.18, 0.12, N_PASSES)
    return [PassSpec(float(k), float(z), OMEGA_OP_RAD_S, **PASS_TIMING)
            for k, z in zip(k1, zeta, strict=True)]


def simulate_hour() -> Recording:
    """The simulated hour (about 3602 s)."""
    rec, _ = simulate_run(paper_damped(), hour_passes(), SensorSpec(speed_rate_hz=SPEED_RATE_HZ),
                          seed=SEED, t0_ns=EPOCH_NS, source="hour.mcap")
    return rec


def simulate_lot_hour() -> Recording:
    """About an hour on a lot (:func:`pipeline.simulate.lot_run.simulate_lot`):
    the paper's machine on a compacting random soil field, RTK fixes at 10 Hz."""
    spec = LotSpec(lanes=LOT_LANES, passes_per_lane=LOT_PASSES_PER_LANE)
    rec, _, _ = simulate_lot(lot_machine(paper_damped(), spec), spec, SoilSpec(),
                             SensorSpec(speed_rate_hz=SPEED_RATE_HZ), seed=LOT_SEED,
                             t0_ns=EPOCH_NS, source="lot_hour.mcap")
    return rec


def ensure_lot_inputs(folder: Path = INPUTS_DIR, log=print) -> dict[str, Path]:
    """Paths of the lot hour with and without its position, made when missing."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = {key: folder / name for key, name in LOT_FILES.items()}
    if all(p.exists() for p in paths.values()):
        return paths
    t = time.perf_counter()
    rec = simulate_lot_hour()
    log(f"simulated the lot hour ({rec.t_end_s:.0f} s) in {time.perf_counter() - t:.1f} s")
    write_mcap(paths["lot_hour"], rec, encoding="protobuf", **MCAP_OPTIONS)
    write_mcap(paths["lot_hour_no_position"], dataclasses.replace(rec, gnss=None),
               encoding="protobuf", **MCAP_OPTIONS)
    return paths


def repeat_recording(rec: Recording, times: int) -> Recording:
    """``rec`` laid ``times`` times end to end on one continuous time axis.

    The period is the accelerometer channels' grid length, so the samples of
    repeat ``k + 1`` follow those of repeat ``k`` on the same grid; speed samples
    and pass markers are shifted by the same period, pass numbers continue.
    """
    ch0 = next(iter(rec.channels.values()))
    period_s = ch0.values.size / ch0.rate_hz
    channels = {name: dataclasses.replace(ch, values=np.tile(ch.values, times),
                                          flags=np.tile(ch.flags, times))
                for name, ch in rec.channels.items()}
    speed = None
    if rec.speed is not None:
        shifts = np.repeat(np.arange(times) * period_s, rec.speed.t_s.size)
        speed = SpeedSeries(np.tile(rec.speed.t_s, times) + shifts, np.tile(rec.speed.rpm, times))
    n_pass = max((m.pass_no for m in rec.pass_markers), default=0)
    markers = [PassMarker(m.t_s + k * period_s, m.pass_no + k * n_pass, m.event)
               for k in range(times) for m in rec.pass_markers]
    return dataclasses.replace(rec, channels=channels, speed=speed, pass_markers=markers)


def ensure_inputs(folder: Path = INPUTS_DIR, log=print, day: bool = False) -> dict[str, Path]:
    """Paths of the benchmark inputs, generating the missing ones.

    Parameters
    ----------
    folder : Path
        Where the inputs live (created if needed).
    log : callable
        Progress messages.
    day : bool
        Also the 24-hour log (``DAY_FILE``).

    Returns
    -------
    dict
        ``FILES`` keys to paths; ``"generation_s"`` timings are logged.
    """
    folder.mkdir(parents=True, exist_ok=True)
    files = {**FILES, **dict([DAY_FILE])} if day else FILES
    paths = {key: folder / name for key, name in files.items()}
    missing = [k for k, p in paths.items() if not p.exists()]
    if "hour_csv" not in missing and not paths["hour_csv"].with_suffix(".machine.toml").exists():
        missing.append("hour_csv")  # the export reads its machine from the file beside it
    if not missing:
        return paths
    t = time.perf_counter()
    rec = simulate_hour()
    log(f"simulated {rec.t_end_s:.0f} s in {time.perf_counter() - t:.1f} s")
    for key in missing:
        t = time.perf_counter()
        if key == "hour_json":
            write_mcap(paths[key], rec, encoding="json", **MCAP_OPTIONS)
        elif key == "hour_protobuf":
            write_mcap(paths[key], rec, encoding="protobuf", **MCAP_OPTIONS)
        elif key == "hour_csv":
            write_csv(paths[key], rec, machine_file=True)
        elif key in ("ten_hours_protobuf", "day_protobuf"):
            times = REPEATS_10H if key == "ten_hours_protobuf" else REPEATS_24H
            write_mcap(paths[key], repeat_recording(rec, times), encoding="protobuf",
                       **MCAP_OPTIONS)
        log(f"wrote {paths[key].name} ({paths[key].stat().st_size / 1e6:.1f} MB) "
            f"in {time.perf_counter() - t:.1f} s")
    return paths


if __name__ == "__main__":
    ensure_inputs()
    ensure_lot_inputs()

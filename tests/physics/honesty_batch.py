"""Logs from the independent simulator, written as a logger would, with the
world departing from the machine file: sensor gains, machine parameters,
soil varying along the lane, ramps, unilateral contact.

Each log holds the passes of one machine (they share its true parameters and
its sensors). The truth of each pass is its soil stiffness where the run-up
and the run-down cross the resonance and its mean over steady operation.
Generated logs are cached under pytest's cache folder by a hash of this
module and of :mod:`independent`, so a batch is simulated once per generator.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pipeline.io.mcap_writer import write_mcap
from pipeline.model.tolerances import calibrated
from pipeline.recording import Channel, PassMarker, Recording, SpeedSeries
from pipeline.simulate.samples import heavy_roller, paper_damped

from . import independent as ind

RATE_HZ = 1000.0
PICKUP_HZ = 50.0
T0_NS = 1_780_300_800_000_000_000
NAMES = ("drum_accel", "frame_front_accel", "frame_rear_accel")


@dataclass(frozen=True)
class PassPlan:
    k1: float
    zeta: float
    omega_op: float
    t_up: float
    t_down: float
    t_steady: float = 6.0
    gradient: float = 0.0
    spot_depth: float = 0.0
    unilateral: bool = True
    #: more of :class:`independent.Soil` as (name, value) pairs, its times in
    #: seconds from the pass's run-up start (``box_t0_s``, ``box_t1_s``)
    soil_extra: tuple = ()
    #: markers inside the steady part: a pass with neither run-up nor run-down
    steady_only: bool = False


@dataclass(frozen=True)
class LogPlan:
    """One log: the machine file, how the real machine and sensors differ,
    its passes and its sensors' noise."""

    name: str
    machine: str  # "paper" or "heavy"
    factors: dict  # TrueRoller factors against the machine file
    drum_gain: float
    frame_gain: float
    passes: tuple[PassPlan, ...]
    drum_noise: float = 0.2
    lag_s: float = 0.04
    markers: bool = True
    seed: int = 0
    drum_range: float = math.inf  # the drum sensor's rail (m/s^2)
    #: declared tolerances of the machine file (``calibrated`` keywords); None:
    #: the defaults
    tolerances: dict | None = None
    #: the eccentric's phase pulse (theta = phase_ref_rad + 2 pi k) with this
    #: timing jitter (s, 1-sigma); NaN: no pulse
    pulse_jitter_s: float = math.nan


def machine_file(kind: str):
    """``paper`` (the paper's machine, damped mounts), ``paper_low`` (the same
    at its low amplitude, m0r halved) or ``heavy``."""
    if kind == "heavy":
        return heavy_roller()
    m = paper_damped()
    return dataclasses.replace(m, m0r_kgm=1.0, machine_id="bratu-low-amplitude") \
        if kind == "paper_low" else m


def generator_hash() -> str:
    h = hashlib.sha256()
    for f in (Path(__file__), Path(ind.__file__)):
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _pass_truth(roller: ind.TrueRoller, soil: ind.Soil, drive: ind.PassDrive, offset: float):
    tu, td = ind.crossing_times(roller, soil, drive)
    t1, t2, t3, _ = drive.edges
    ts = np.linspace(t2, t3, 50)
    k = lambda tt: float(soil.k1_at(np.array([tt]), drive)[0])  # noqa: E731
    tt = np.arange(t1, drive.edges[3], 0.02)
    return {"track_t_s": (offset + tt).tolist(), "track_k1": soil.k1_at(tt, drive).tolist(),
            "k1_up": k(tu) if np.isfinite(tu) else math.nan,
            "k1_down": k(td) if np.isfinite(td) else math.nan,
            "k1_steady": float(np.mean(soil.k1_at(ts, drive))),
            "t_start_s": offset + t1, "t_end_s": offset + drive.edges[3]}


def simulate_logs(plans: list[LogPlan]) -> tuple[list[Recording], list[list[dict]]]:
    """Simulate every pass of every log in one vectorized batch; assemble the
    logs with their sensors. Returns the recordings and the truth per pass."""
    rollers, soils, drives, where = [], [], [], []
    for li, lp in enumerate(plans):
        r = ind.TrueRoller.of(machine_file(lp.machine), **lp.factors)
        for pi, pp in enumerate(lp.passes):
            d = ind.PassDrive(pp.omega_op, pp.t_up, pp.t_steady, pp.t_down)
            t1, _, t3, _ = d.edges
            extra = {k: (v + t1 if k in ("box_t0_s", "box_t1_s") else v)
                     for k, v in pp.soil_extra}
            soils.append(ind.Soil(pp.k1, pp.zeta, pp.gradient, pp.spot_depth,
                                  spot_t_s=0.5 * (d.edges[1] + t3), unilateral=pp.unilateral,
                                  **extra))
            rollers.append(r)
            drives.append(d)
            where.append((li, pi))
    res = ind.simulate_batch(rollers, soils, drives, RATE_HZ)
    recs, truths = [], []
    for li, lp in enumerate(plans):
        idx = [b for b, w in enumerate(where) if w[0] == li]
        rec, truth = _assemble(lp, [rollers[b] for b in idx], [soils[b] for b in idx],
                               [drives[b] for b in idx], res, idx)
        recs.append(rec)
        truths.append(truth)
    return recs, truths


def _assemble(lp: LogPlan, rollers, soils, drives, res: ind.BatchResult, idx):
    rng = np.random.default_rng(lp.seed)
    pieces, speed_t, speed_w, markers, truth, pulses = [], [], [], [], [], []
    offset = 0.0
    for k, b in enumerate(idx):
        n = int(round(drives[k].duration_s * RATE_HZ))
        acc = res.accel_mps2[b, :n]
        pieces.append(acc)
        tp = np.arange(0.0, drives[k].duration_s, 1.0 / PICKUP_HZ)
        w = ind.drive_arrays([drives[k]], tp - lp.lag_s)[0][0]
        speed_t.append(tp + offset)
        speed_w.append(w)
        t1, t2, t3, t4 = drives[k].edges
        m0, m1 = (t2 + 0.5, t3 - 0.5) if lp.passes[k].steady_only else (t1 - 0.5, t4 + 0.5)
        markers += [PassMarker(offset + m0, k + 1, "start"),
                    PassMarker(offset + m1, k + 1, "end")]
        if np.isfinite(lp.pulse_jitter_s):
            pulses.append(offset + _pulse_times(drives[k], rng, lp.pulse_jitter_s))
        tr = _pass_truth(rollers[k], soils[k], drives[k], offset)
        tr.update(lifted_steady=float(res.lifted_fraction_steady[b]),
                  lifted_sweep=float(res.lifted_fraction_sweep[b]), plan=asdict(lp.passes[k]))
        truth.append(tr)
        offset += drives[k].duration_s
    acc = np.concatenate(pieces)
    n = acc.shape[0]
    gains = np.array([lp.drum_gain, lp.frame_gain, lp.frame_gain])
    noise = np.array([lp.drum_noise, 0.03, 0.03])
    bias = np.array([0.05, -0.03, 0.02])
    acc = acc * gains + bias + noise * rng.standard_normal(acc.shape)
    acc[:, 0] = np.clip(acc[:, 0], -lp.drum_range, lp.drum_range)
    channels = {nm: Channel(nm, 0.0, RATE_HZ, acc[:, j].astype(np.float32),
                            np.zeros(n, np.uint8), sensor=f"{nm}-ind")
                for j, nm in enumerate(NAMES)}
    rpm = np.concatenate(speed_w) * 60.0 / (2.0 * np.pi)
    rpm = np.where(rpm > 0, np.maximum(np.round(rpm + rng.normal(0.0, 1.0, rpm.size)), 0.0),
                   0.0)
    machine = machine_file(lp.machine)
    if lp.tolerances is not None:
        machine = calibrated(machine, **lp.tolerances)
    rec = Recording(source=f"{lp.name}.mcap", path="", sha256="", format="mcap", t0_ns=T0_NS,
                    machine=machine, machine_source="test",
                    channels=channels, speed=SpeedSeries(np.concatenate(speed_t), rpm),
                    pass_markers=markers if lp.markers else [],
                    phase_pulse_t_s=np.concatenate(pulses) if pulses else None)
    return rec, truth


def _pulse_times(drive: ind.PassDrive, rng, jitter_s: float) -> np.ndarray:
    """Instants where the true eccentric angle passes 0 (mod 2 pi), by
    interpolation of the closed-form angle on a 10 us grid, plus jitter."""
    t = np.arange(0.0, drive.duration_s, 1e-5)
    th = ind.drive_arrays([drive], t)[2][0]
    k = np.arange(1, int(th[-1] // (2 * np.pi)) + 1) * 2 * np.pi
    return np.interp(k, th, t) + rng.normal(0.0, jitter_s, k.size)


def write_logs(folder: Path, plans: list[LogPlan]) -> list[tuple[Path, list[dict]]]:
    """Simulate and write the logs (MCAP) into ``folder``, or reuse them when
    the folder already holds this generator's output for these plans."""
    folder.mkdir(parents=True, exist_ok=True)
    key = hashlib.sha256((generator_hash() + repr(plans)).encode()).hexdigest()[:16]
    index = folder / f"batch-{key}.json"
    if index.is_file():
        stored = json.loads(index.read_text())
        if all((folder / p).is_file() for p, _ in stored):
            return [(folder / p, t) for p, t in stored]
    recs, truths = simulate_logs(plans)
    out = []
    for rec, truth in zip(recs, truths, strict=True):
        path = folder / rec.source
        write_mcap(path, rec)
        out.append((path.name, truth))
    index.write_text(json.dumps(out))
    return [(folder / p, t) for p, t in out]


def covered(row: dict, truth: dict) -> tuple[bool, float]:
    """Whether the row's 95 % interval covers the pass's stiffness (either
    crossing's or the steady mean), and the log error against the nearest."""
    k, lo, hi = (float(row.get(c, math.nan)) for c in ("k1_n_per_m", "k1_low_n_per_m",
                                                       "k1_high_n_per_m"))
    truths = [v for v in (truth["k1_up"], truth["k1_down"], truth["k1_steady"])
              if np.isfinite(v)]
    if not np.isfinite(k):
        return False, math.nan
    err = min((math.log(k / v) for v in truths), key=abs)
    return any(lo <= v <= hi for v in truths), err


def _rows(path: str) -> list[dict]:
    from pipeline.batch import analyze_file, single_threaded_blas

    single_threaded_blas()
    fr = analyze_file(path)
    assert fr.status == "read", fr.reason
    rows = []
    for pa in fr.passes:
        row = dict(pa.result.row)
        tr = pa.result.track
        # the stiffness track rides along for the tests (never written)
        row["_track"] = None if tr is None else (tr.t_s, tr.k1_n_per_m, tr.k1_low_n_per_m,
                                                 tr.k1_high_n_per_m, tr.flag)
        rows.append(row)
    return rows


def track_coverage(row: dict, truth: dict) -> tuple[int, int, float]:
    """Points of the row's track with a value, how many of their 95 % intervals
    cover the soil's truth at the point, and their RMS log error."""
    if row.get("_track") is None:
        return 0, 0, math.nan
    t, k, lo, hi, _ = (np.asarray(v) for v in row["_track"])
    true = np.interp(t, truth["track_t_s"], truth["track_k1"])
    have = np.isfinite(k)
    if not have.any():
        return 0, 0, math.nan
    err = np.log(k[have] / true[have])
    return int(have.sum()), int(np.sum((lo[have] <= true[have]) & (true[have] <= hi[have]))), \
        float(np.sqrt(np.mean(err**2)))


def analyze_logs(paths: list[Path], workers: int = 2) -> list[list[dict]]:
    """Rows of every pass of every log, analyzed by ``analyze_file`` (the whole
    chain, reader to fit) in ``workers`` processes."""
    from concurrent.futures import ProcessPoolExecutor

    if workers <= 1:
        return [_rows(str(p)) for p in paths]
    with ProcessPoolExecutor(workers) as ex:
        return list(ex.map(_rows, [str(p) for p in paths]))


def analyzed_passes(folder: Path, plans: list[LogPlan]) -> dict[str, list]:
    """Per log name, ``(PassResult, truth)`` of each pass: the logs written (or
    reused) in ``folder`` and analyzed by ``analyze_file``, the whole chain."""
    from pipeline.batch import analyze_file, single_threaded_blas

    single_threaded_blas()
    out = {}
    for path, truth in write_logs(folder, plans):
        fr = analyze_file(str(path))
        assert fr.status == "read", fr.reason
        out[path.stem] = [(pa.result, tr) for pa, tr in zip(fr.passes, truth, strict=True)]
    return out


def cache_folder(request, name: str) -> Path:
    """pytest's cache folder for the generated logs (kept between runs), or a
    temporary one when the cache plugin is off."""
    cache = getattr(request.config, "cache", None)
    if cache is not None:
        return Path(cache.mkdir(name))
    return request.getfixturevalue("tmp_path_factory").mktemp(name)

"""Logs from the independent simulator, written as a logger would, with the
world departing from the machine file: sensor gains, machine parameters,
soil varying along the lane, ramps, unilateral contact; amplitude settings
(per pass, or changed inside one, logged or not), more mass vibrating with
the drum than the file's (soil moving with it), a phase pulse later than
the file says.

Each log holds the passes of one machine (they share its true parameters and
its sensors). The truth of each pass is its soil stiffness where the run-up
and the run-down cross the resonance and its mean over steady operation.
Generated logs are cached under pytest's cache folder by a hash of this
module and of :mod:`independent`, so a batch is simulated once per generator.
Reading them back against the truth is :mod:`honesty_analysis`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pipeline.io.mcap import schemas
from pipeline.io.mcap import writer as writer_module
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import machine as machine_module
from pipeline.model.tolerances import calibrated
from pipeline.recording import AmplitudeSeries, Channel, PassMarker, Recording, SpeedSeries
from pipeline.simulate.samples import heavy_roller, paper_damped

from . import independent as ind
from .honesty_analysis import (  # noqa: F401  (the batches' one import place)
    analyze_logs,
    analyzed_files,
    cache_folder,
    covered,
    track_coverage,
)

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
    #: the amplitude setting the pass runs at (kg m, nominal: the true moment
    #: is it times the log's ``m0r`` factor); NaN: the machine file's ``m0r_kgm``
    m0r_kgm: float = math.nan
    #: a change of setting inside the pass, to ``switch_to_kgm`` (kg m): a
    #: raised cosine of ``switch_s`` from ``switch_t_s`` after the run-up's
    #: start; NaN: none
    switch_to_kgm: float = math.nan
    switch_t_s: float = 0.0
    switch_s: float = 0.3
    #: mass vibrating with the drum beyond the true drum's (soil moving with
    #: it), relative to the drum: 0.05 is 5 % more; its weight rests on the
    #: soil spring with the drum's (the unilateral contact's static load)
    m1_added: float = 0.0


@dataclass(frozen=True)
class LogPlan:
    """One log: the machine file, how the real machine and sensors differ,
    its passes and its sensors' noise."""

    name: str
    machine: str  # "paper", "paper_low", "heavy" or "light"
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
    #: the amplitude settings the machine file declares (kg m, its
    #: ``m0r_settings_kgm``; its ``m0r_kgm`` is then the first); (): none
    m0r_settings_kgm: tuple = ()
    #: the setting in force logged (``/vibrator/amplitude``) at each pass's
    #: start and at each change; False: the analysis must find it
    amplitude_logged: bool = False
    #: every logged pulse this much (s) behind the true instant, the machine
    #: file declaring none (``phase_pulse_delay_s`` 0)
    pulse_delay_s: float = 0.0
    #: the drum sensor's rail at this fraction of the log's steady drum peak
    #: (after the gain), undeclared: flat tops of a sample or two a cycle; NaN:
    #: ``drum_range`` alone
    drum_rail_of_steady_peak: float = math.nan


def light_roller():
    """A light single-drum roller: 1.2 t drum, 1.5 t chassis, 0.5 t traction group."""
    return machine_module.Machine.from_physical(
        m1_kg=1200.0, chassis_kg=1500.0, traction_kg=500.0, chassis_j_kgm2=1800.0,
        k2_n_per_m=0.8e6, k3_n_per_m=1.0e6, a_m=0.9, b_m=1.0, m0r_kgm=0.8,
        c2_ns_per_m=6.0e3, c3_ns_per_m=6.0e3, machine_id="light-roller-sim")


def machine_file(kind: str):
    """``paper`` (the paper's machine, damped mounts), ``paper_low`` (the same
    at its low amplitude, m0r halved), ``heavy`` (4.5 t drum) or ``light``
    (1.2 t drum)."""
    if kind == "heavy":
        return heavy_roller()
    if kind == "light":
        return light_roller()
    m = paper_damped()
    return dataclasses.replace(m, m0r_kgm=1.0, machine_id="bratu-low-amplitude") \
        if kind == "paper_low" else m


def declared_machine(lp: LogPlan, with_tolerances: bool = True):
    """The machine file as the log declares it: its kind, its amplitude
    settings (``m0r_kgm`` the first) and its tolerances."""
    m = machine_file(lp.machine)
    if lp.m0r_settings_kgm:
        settings = tuple(float(v) for v in lp.m0r_settings_kgm)
        m = dataclasses.replace(m, m0r_kgm=settings[0], m0r_settings_kgm=settings)
    if with_tolerances and lp.tolerances is not None:
        m = calibrated(m, **lp.tolerances)
    return m


def pass_setting_kgm(pp: PassPlan, machine) -> float:
    """The nominal setting a pass starts at (kg m)."""
    return float(pp.m0r_kgm) if np.isfinite(pp.m0r_kgm) else float(machine.m0r_kgm)


def generator_hash() -> str:
    """A hash of what makes the logs: this module, the simulator, and the
    writer with the machine record it writes (a log cached before the writer
    learnt a topic or key would lack it)."""
    h = hashlib.sha256()
    for f in (Path(__file__), Path(ind.__file__), Path(writer_module.__file__),
              Path(schemas.__file__), Path(machine_module.__file__)):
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
            "t_start_s": offset + t1, "t_end_s": offset + drive.edges[3],
            "m1_kg": roller.m1, "switch_t_s": offset + drive.m0r_switch_t_s}


def _pass_world(r: ind.TrueRoller, machine, pp: PassPlan):
    """The true roller and the drive of one pass: its amplitude setting, a
    change of it inside the pass, the mass moving with the drum."""
    changes = {}
    setting = pass_setting_kgm(pp, machine)
    if np.isfinite(pp.m0r_kgm):
        # the log's m0r factor (the eccentric as machined) holds at every setting
        changes["m0r"] = r.m0r * setting / machine.m0r_kgm
    if pp.m1_added:
        changes["m1"] = r.m1 * (1.0 + pp.m1_added)
    roller = dataclasses.replace(r, **changes) if changes else r
    d = ind.PassDrive(pp.omega_op, pp.t_up, pp.t_steady, pp.t_down)
    if np.isfinite(pp.switch_to_kgm):
        d = dataclasses.replace(d, m0r_switch_t_s=d.edges[0] + pp.switch_t_s,
                                m0r_ratio=pp.switch_to_kgm / setting, m0r_switch_s=pp.switch_s)
    return roller, d


def simulate_logs(plans: list[LogPlan]) -> tuple[list[Recording], list[list[dict]]]:
    """Simulate every pass of every log in one vectorized batch; assemble the
    logs with their sensors. Returns the recordings and the truth per pass."""
    rollers, soils, drives, where = [], [], [], []
    for li, lp in enumerate(plans):
        machine = declared_machine(lp, with_tolerances=False)
        r = ind.TrueRoller.of(machine, **lp.factors)
        for pi, pp in enumerate(lp.passes):
            roller, d = _pass_world(r, machine, pp)
            t1, _, t3, _ = d.edges
            extra = {k: (v + t1 if k in ("box_t0_s", "box_t1_s") else v)
                     for k, v in pp.soil_extra}
            soils.append(ind.Soil(pp.k1, pp.zeta, pp.gradient, pp.spot_depth,
                                  spot_t_s=0.5 * (d.edges[1] + t3), unilateral=pp.unilateral,
                                  **extra))
            rollers.append(roller)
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


def _settings_log(lp: LogPlan, machine, drives, offsets) -> AmplitudeSeries | None:
    """The logged setting: one entry at each pass's start, one at each change
    (when the operator's command comes: the transition's start)."""
    if not lp.amplitude_logged:
        return None
    t, m = [], []
    for pp, d, off in zip(lp.passes, drives, offsets, strict=True):
        t.append(off)
        m.append(pass_setting_kgm(pp, machine))
        if np.isfinite(pp.switch_to_kgm):
            t.append(off + d.m0r_switch_t_s)
            m.append(float(pp.switch_to_kgm))
    return AmplitudeSeries(np.array(t, float), np.array(m, float))


def _assemble(lp: LogPlan, rollers, soils, drives, res: ind.BatchResult, idx):
    rng = np.random.default_rng(lp.seed)
    machine = declared_machine(lp)
    pieces, speed_t, speed_w, markers, truth, pulses, offsets = [], [], [], [], [], [], []
    offset = 0.0
    for k, b in enumerate(idx):
        pp, d = lp.passes[k], drives[k]
        n = int(round(d.duration_s * RATE_HZ))
        pieces.append(res.accel_mps2[b, :n])
        tp = np.arange(0.0, d.duration_s, 1.0 / PICKUP_HZ)
        speed_t.append(tp + offset)
        speed_w.append(ind.drive_arrays([d], tp - lp.lag_s)[0][0])
        t1, t2, t3, t4 = d.edges
        m0, m1 = (t2 + 0.5, t3 - 0.5) if pp.steady_only else (t1 - 0.5, t4 + 0.5)
        markers += [PassMarker(offset + m0, k + 1, "start"),
                    PassMarker(offset + m1, k + 1, "end")]
        if np.isfinite(lp.pulse_jitter_s):
            # the undeclared latency: every pulse logged late by it
            pulses.append(offset + (_pulse_times(d, rng, lp.pulse_jitter_s)
                                    + lp.pulse_delay_s))
        tr = _pass_truth(rollers[k], soils[k], d, offset)
        setting = pass_setting_kgm(pp, machine)
        tr.update({k: float(v[b]) for k, v in res.extra.items()},
                  static_load_n=rollers[k].static_drum_load_n)
        tr.update(lifted_steady=float(res.lifted_fraction_steady[b]),
                  lifted_sweep=float(res.lifted_fraction_sweep[b]), plan=asdict(pp),
                  m0r_kgm=setting, m0r_end_kgm=float(pp.switch_to_kgm)
                  if np.isfinite(pp.switch_to_kgm) else setting)
        truth.append(tr)
        offsets.append(offset)
        offset += d.duration_s
    acc = np.concatenate(pieces)
    if np.isfinite(lp.drum_rail_of_steady_peak):
        lp = dataclasses.replace(lp, drum_range=_steady_rail(lp, acc, drives, offsets))
    channels, rpm = _sensors(lp, acc, np.concatenate(speed_w), rng)
    rec = Recording(source=f"{lp.name}.mcap", path="", sha256="", format="mcap", t0_ns=T0_NS,
                    machine=machine, machine_source="test",
                    channels=channels, speed=SpeedSeries(np.concatenate(speed_t), rpm),
                    pass_markers=markers if lp.markers else [],
                    phase_pulse_t_s=np.concatenate(pulses) if pulses else None,
                    amplitude=_settings_log(lp, machine, drives, offsets))
    return rec, truth


def _steady_rail(lp: LogPlan, acc: np.ndarray, drives, offsets) -> float:
    """The rail at ``drum_rail_of_steady_peak`` of the drum's largest steady
    reading (m/s^2, after the sensor's gain)."""
    t = np.arange(acc.shape[0]) / RATE_HZ
    steady = np.zeros(t.size, bool)
    for d, off in zip(drives, offsets, strict=True):
        steady |= (t >= off + d.edges[1]) & (t < off + d.edges[2])
    return float(lp.drum_rail_of_steady_peak * lp.drum_gain * np.max(np.abs(acc[steady, 0])))


def _sensors(lp: LogPlan, acc: np.ndarray, omega: np.ndarray, rng):
    """The accelerometers (gain, bias, noise, the drum's rail) and the speed
    pickup (whole rpm with 1 rpm of noise) as the logger writes them."""
    n = acc.shape[0]
    gains = np.array([lp.drum_gain, lp.frame_gain, lp.frame_gain])
    noise = np.array([lp.drum_noise, 0.03, 0.03])
    bias = np.array([0.05, -0.03, 0.02])
    acc = acc * gains + bias + noise * rng.standard_normal(acc.shape)
    acc[:, 0] = np.clip(acc[:, 0], -lp.drum_range, lp.drum_range)
    channels = {nm: Channel(nm, 0.0, RATE_HZ, acc[:, j].astype(np.float32),
                            np.zeros(n, np.uint8), sensor=f"{nm}-ind")
                for j, nm in enumerate(NAMES)}
    rpm = omega * 60.0 / (2.0 * np.pi)
    rpm = np.where(rpm > 0, np.maximum(np.round(rpm + rng.normal(0.0, 1.0, rpm.size)), 0.0),
                   0.0)
    return channels, rpm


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


def analyzed_passes(folder: Path, plans: list[LogPlan]) -> dict[str, list]:
    """Per log name, ``(PassResult, truth)`` of each pass: the logs written (or
    reused) in ``folder`` and analyzed by ``analyze_file``, the whole chain."""
    return analyzed_files(write_logs(folder, plans))

"""A simulated contract log cut into files as a rotating logger writes them.

:func:`cut` splits a :class:`~pipeline.recording.Recording` at a time: every
sample, speed reading, marker, pulse, setting and fix before it goes to the
first part, the rest to the second, whose time zero is its first sample (as
the reader gives it). :func:`write_parts` writes the parts with the project's
own writer (:func:`pipeline.io.mcap.writer.write_mcap`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from pipeline.io.mcap.writer import write_mcap
from pipeline.recording import AmplitudeSeries, GnssSeries, PassMarker, Recording, SpeedSeries


def _times(t: np.ndarray | None, lo: float, hi: float, shift: float):
    if t is None:
        return None, None
    keep = (t >= lo) & (t < hi)
    return keep, t[keep] - shift


def _part(rec: Recording, lo: float, hi: float, source: str) -> Recording:
    """The stretch ``lo <= t < hi`` of ``rec``, its time zero its first sample."""
    chans = {n: c.window(lo, hi) for n, c in rec.channels.items()}
    firsts = [c.t0_s for c in chans.values() if len(c)]
    if rec.speed is not None:
        k, _ = _times(rec.speed.t_s, lo, hi, 0.0)
        if k.any():
            firsts.append(float(rec.speed.t_s[k][0]))
    shift = min(firsts)
    out = dataclasses.replace(
        rec, source=source, t0_ns=rec.t0_ns + round(shift * 1e9),
        channels={n: dataclasses.replace(c, t0_s=c.t0_s - shift) for n, c in chans.items()},
        pass_markers=[PassMarker(m.t_s - shift, m.pass_no, m.event) for m in rec.pass_markers
                      if lo <= m.t_s < hi], warnings=[], processing=[])
    if rec.speed is not None:
        k, t = _times(rec.speed.t_s, lo, hi, shift)
        out.speed = SpeedSeries(t, rec.speed.rpm[k])
    if rec.phase_pulse_t_s is not None:
        out.phase_pulse_t_s = _times(rec.phase_pulse_t_s, lo, hi, shift)[1]
    if rec.amplitude is not None:
        a = rec.amplitude.window(lo, hi)
        # the setting in force at the cut is logged again at the new file's start
        out.amplitude = AmplitudeSeries(np.maximum(a.t_s - shift, 0.0), a.m0r_kgm)
    if rec.gnss is not None:
        k, t = _times(rec.gnss.t_s, lo, hi, shift)
        out.gnss = GnssSeries(t, *(getattr(rec.gnss, f.name)[k]
                                   for f in dataclasses.fields(GnssSeries)[1:]))
    return out


def cut(rec: Recording, cuts_s: list[float], stems: list[str]) -> list[Recording]:
    """``rec`` cut at each time of ``cuts_s`` (s), one part per name of ``stems``."""
    edges = [-1e9, *cuts_s, 1e9]  # finite: the channels index by time
    return [_part(rec, edges[k], edges[k + 1], f"{stems[k]}.mcap")
            for k in range(len(stems))]


def write_parts(folder: Path, parts: list[Recording], **options) -> list[Path]:
    """Each part as ``folder/<source>`` (JSON, zstd chunks by default)."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for p in parts:
        path = folder / p.source
        write_mcap(path, p, **options)
        paths.append(path)
    return paths


def write_bag_metadata(folder: Path, names: list[str], t0_ns: int) -> Path:
    """A ROS 2 bag's ``metadata.yaml`` naming ``names`` in order (as rosbag2 writes it)."""
    lines = ["rosbag2_bagfile_information:", "  version: 5", "  storage_identifier: mcap",
             "  relative_file_paths:", *(f"    - {n}" for n in names),
             "  starting_time:", f"    nanoseconds_since_epoch: {t0_ns}", "  files:"]
    for n in names:
        lines += [f"    - path: {n}", "      starting_time:",
                  f"          nanoseconds_since_epoch: {t0_ns}"]
    path = folder / "metadata.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path

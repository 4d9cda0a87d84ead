"""One recording from the files a logger rotated (contract v3 section 1).

The files of one recording (:mod:`pipeline.rotation`) are read one by one
and joined here before the passes are found, so a pass cut by a rotation is
one pass. Time zero is the recording's first sample; each file's times are
shifted by its start (nothing, when the files were read with the
recording's time zero, as :func:`pipeline.batch_unit.read_unit` reads them,
so that the times in the words of their warnings are the recording's too). Per channel the files' samples go onto one uniform
grid: a gap between files (below the 5 s of a rotation) becomes
``FLAG_DROPPED`` samples, never interpolated; samples a logger wrote into
both files are kept once. Speed samples, pass markers (a ``start`` in one
file and its ``end`` in the next pair up once joined), phase pulses,
amplitude settings, GNSS fixes and warnings are joined in time order.

Memory: each channel's joined arrays are allocated empty (their pages are
taken as they are written) and each file's samples are let go as soon as
they are copied, so joining holds little more than the recording itself,
never two copies of it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..recording import (
    FLAG_DROPPED,
    AmplitudeSeries,
    Channel,
    GnssSeries,
    PassMarker,
    Recording,
    SpeedSeries,
)

#: A file's samples this far off the grid of the files before (in samples)
#: are worth a warning: a restarted logger, not a rotation.
OFF_GRID_SAMPLES = 0.01


def join_recordings(parts: list[Recording], sha256: str) -> Recording:
    """The recording of several rotated files, in time order.

    Parameters
    ----------
    parts : list of Recording
        The files as read, the recording's first file first. Their channels
        are moved out (``parts[k].channels`` is left empty).
    sha256 : str
        The recording's digest (:attr:`pipeline.rotation.Unit.sha256`).

    Returns
    -------
    Recording
        ``source``, ``path``, machine and format of the first file; ``t0_ns``
        the earliest part's; warnings as the files gave them (each naming its
        file), their times counted from the recording's start.
    """
    if len(parts) == 1:
        return parts[0]
    t0_ns = min(p.t0_ns for p in parts)
    offs = [(p.t0_ns - t0_ns) / 1e9 for p in parts]
    first = parts[0]
    rec = Recording(source=first.source, path=first.path, sha256=sha256, format=first.format,
                    t0_ns=t0_ns, machine=first.machine, machine_source=first.machine_source,
                    channels={}, speed=None)
    for p, off in zip(parts, offs, strict=True):
        rec.warnings += [dataclasses.replace(w, t_s=None if w.t_s is None else w.t_s + off)
                         for w in p.warnings]
        rec.processing += p.processing
        for name, sensor in p.sensors.items():
            rec.sensors.setdefault(name, sensor)
    rec.record("joined " + ", ".join(f"{p.source} (from t={off:.3f} s)"
                                     for p, off in zip(parts, offs, strict=True))
               + " as one recording (a logger's rotated files)")
    rec.speed = _speed(parts, offs, rec)
    rec.pass_markers = _markers(parts, offs)
    rec.phase_pulse_t_s = _pulses(parts, offs, rec)
    rec.amplitude = _amplitude(parts, offs)
    rec.gnss = _gnss(parts, offs)
    last = parts[-1]
    # an earlier file cut short has its lost stretch flagged; only the last one ends the data
    if last.complete_until_s is not None:
        rec.complete_until_s = float(last.complete_until_s) + offs[-1]
    names = list(dict.fromkeys(n for p in parts for n in p.channels))
    for name in names:
        ch = _channel(name, parts, offs, rec)
        if ch is not None:
            rec.channels[name] = ch
    return rec


def _after(t_s: np.ndarray, last: float) -> np.ndarray:
    """Which of a file's times come after the files before it (``last``)."""
    return t_s > last


def _series(parts: list[Recording], offs: list[float], get) -> list[tuple[np.ndarray, int]]:
    """Per file ``(keep, k)``: which of its entries ``get(part)`` (times, s) are
    after the files before, and the file's index; files without entries left out."""
    out, last = [], -math.inf
    for k, (p, off) in enumerate(zip(parts, offs, strict=True)):
        t = get(p)
        if t is None or not len(t):
            continue
        keep = _after(np.asarray(t, float) + off, last)
        out.append((keep, k))
        if keep.any():
            last = float(np.max(np.asarray(t, float)[keep])) + off
    return out


def _speed(parts: list[Recording], offs: list[float], rec: Recording) -> SpeedSeries | None:
    runs = _series(parts, offs, lambda p: None if p.speed is None else p.speed.t_s)
    if not runs:
        return None
    t = np.concatenate([parts[k].speed.t_s[keep] + offs[k] for keep, k in runs])
    rpm = np.concatenate([parts[k].speed.rpm[keep] for keep, k in runs])
    _told_dropped(rec, runs, parts, "/vibrator/speed", "speed sample(s)")
    return SpeedSeries(t, rpm)


def _pulses(parts: list[Recording], offs: list[float], rec: Recording) -> np.ndarray | None:
    runs = _series(parts, offs, lambda p: p.phase_pulse_t_s)
    if not runs:
        return None if all(p.phase_pulse_t_s is None for p in parts) else np.empty(0)
    _told_dropped(rec, runs, parts, "/vibrator/phase", "phase pulse(s)")
    return np.concatenate([parts[k].phase_pulse_t_s[keep] + offs[k] for keep, k in runs])


def _amplitude(parts: list[Recording], offs: list[float]) -> AmplitudeSeries | None:
    runs = _series(parts, offs, lambda p: None if p.amplitude is None else p.amplitude.t_s)
    if not runs:
        return None
    return AmplitudeSeries(
        np.concatenate([parts[k].amplitude.t_s[keep] + offs[k] for keep, k in runs]),
        np.concatenate([parts[k].amplitude.m0r_kgm[keep] for keep, k in runs]))


def _gnss(parts: list[Recording], offs: list[float]) -> GnssSeries | None:
    runs = _series(parts, offs, lambda p: None if p.gnss is None else p.gnss.t_s)
    if not runs:
        return None
    cols = {f.name: np.concatenate([getattr(parts[k].gnss, f.name)[keep] for keep, k in runs])
            for f in dataclasses.fields(GnssSeries) if f.name != "t_s"}
    t = np.concatenate([parts[k].gnss.t_s[keep] + offs[k] for keep, k in runs])
    return GnssSeries(t_s=t, **cols)


def _told_dropped(rec: Recording, runs, parts: list[Recording], topic: str, what: str) -> None:
    """A warning per file whose entries repeat those of the file before (kept once)."""
    for keep, k in runs:
        n = int(keep.size - np.count_nonzero(keep))
        if n:
            rec.warn(f"{n} {what} of {parts[k].source} timed at or before the end of the file "
                     "before (written into both at the rotation?): kept once", topic)


def _markers(parts: list[Recording], offs: list[float]) -> list[PassMarker]:
    """The pass markers of every file in time order, a marker written into
    both files kept once; a ``start`` before a rotation and its ``end`` after
    it pair up in pass finding, as markers of one file do."""
    seen: set[tuple[int, str, int]] = set()
    out = []
    for p, off in zip(parts, offs, strict=True):
        for m in p.pass_markers:
            t = m.t_s + off
            key = (m.pass_no, m.event, round(t * 1e6))
            if key not in seen:
                seen.add(key)
                out.append(PassMarker(t, m.pass_no, m.event))
    return sorted(out, key=lambda m: (m.t_s, m.event != "end"))


def _is_clean(flags: np.ndarray) -> bool:
    """A compacted channel's flags (:meth:`Channel.compact`): one zero byte seen everywhere."""
    return flags.size == 0 or (flags.strides == (0,) and not flags[0])


def _placed(name: str, parts: list[Recording], offs: list[float], rec: Recording):
    """Each file's samples of the channel as ``(grid index, channel, file)``, the
    channels moved out of the files; the first channel sets the grid."""
    placed, grid = [], None
    for p, off in zip(parts, offs, strict=True):
        ch = p.channels.pop(name, None)
        if ch is None:
            continue
        t = off + ch.t0_s
        if grid is None:
            grid = (t, ch.rate_hz)
            placed.append((0, ch, p.source))
            continue
        if not math.isclose(ch.rate_hz, grid[1], rel_tol=1e-9):
            rec.warn(f"sampled at {ch.rate_hz:g} Hz in {p.source}, at {grid[1]:g} Hz in the "
                     "files before: this file's samples of the channel left out (masked as "
                     "dropped)", name, t)
            continue
        x = (t - grid[0]) * grid[1]
        if abs(x - round(x)) > OFF_GRID_SAMPLES:
            rec.warn(f"the samples of {p.source} lie {abs(x - round(x)) / grid[1] * 1e3:.3f} ms "
                     "off the grid of the files before; placed on the nearest sample", name, t)
        placed.append((round(x), ch, p.source))
    return placed, grid


def _channel(name: str, parts: list[Recording], offs: list[float], rec: Recording
             ) -> Channel | None:
    """One channel across the files, on the first file's grid."""
    placed, grid = _placed(name, parts, offs, rec)
    if grid is None:
        return None
    sensor, unit, dtype = placed[0][1].sensor, placed[0][1].unit, placed[0][1].values.dtype
    t0_s, rate = grid
    pieces, end = [], 0
    for i, ch, source in placed:
        skip = max(0, end - i)
        if skip:
            rec.warn(f"{min(skip, len(ch))} sample(s) of {source} overlap the file before "
                     "(written into both at the rotation?): kept once", name, t0_s + i / rate)
        if skip < len(ch):
            pieces.append((i + skip, ch.values[skip:], ch.flags[skip:], source))
            end = i + len(ch)
    del placed, ch  # the pieces are the only holders of the files' samples now
    gaps = any(s > (pieces[k - 1][0] + pieces[k - 1][1].size) for k, (s, *_) in
               enumerate(pieces) if k)
    flagged = gaps or not all(_is_clean(f) for _, _, f, _ in pieces)
    values = np.empty(end, dtype=dtype)
    flags = np.empty(end, dtype=np.uint8) if flagged else None
    pos, before = 0, ""
    for k in range(len(pieces)):
        s, v, f, source = pieces[k]
        pieces[k] = None  # the file's samples go once copied
        if s > pos:
            values[pos:s] = np.nan
            flags[pos:s] = FLAG_DROPPED
            rec.warn(f"{s - pos} sample(s) ({(s - pos) / rate:.3f} s) missing between {before} "
                     f"and {source} (the rotation), masked as dropped", name, t0_s + pos / rate)
        values[s:s + v.size] = v
        if flags is not None:
            flags[s:s + v.size] = f
        pos, before = s + v.size, source
        del v, f
    return Channel(name, t0_s, rate, values,
                   flags if flags is not None else np.broadcast_to(np.uint8(0), (end,)),
                   sensor, unit)

"""The recording's channels from what the MCAP reader collected.

Accelerometer blocks are assembled into uniform channels
(:mod:`pipeline.io.assemble`), joined by those an input mapping reads from per-sample
topics (:mod:`.mapped`); a channel whose clock reads far from the others is placed
by its counter (:mod:`pipeline.io.clock`); the clock steps the counted channels show are
taken out of the speed samples, phase pulses, amplitude settings and pass
events; speed samples still timed far
outside the accelerometer data are left out; after a cut, the channels cut
earliest are padded to the end of the longest.
"""

from __future__ import annotations

import dataclasses
from array import array
from collections.abc import Callable
from typing import Any

import numpy as np

from ...recording import (
    ACCEL_TOPICS,
    AMPLITUDE_TOPIC,
    FLAG_TRUNCATED,
    PASS_TOPIC,
    PHASE_TOPIC,
    SPEED_TOPIC,
    AmplitudeSeries,
    PassMarker,
    Recording,
    SpeedSeries,
)
from ..amplitude import checked_amplitude
from ..assemble import Assembled, BlockLog, assemble_channel
from ..clock import clock_steps, correct_uncounted, describe, place_far_channels
from ..pulses import checked_pulses

#: Speed samples timed this far outside the accelerometer data are not believed (s).
STRAY_S = 60.0

Pending = list[tuple[str | None, str, int | None]]  # warnings before t0 is known


def accel_channels(col: Any, pending: Pending,
                   add_more: Callable[[dict[str, Assembled | None]], None] | None = None
                   ) -> dict[str, Assembled | None]:
    """Assemble each accelerometer topic's blocks (freed as they are placed),
    let ``add_more`` add the channels of other sources (an input mapping's
    per-sample topics, :mod:`.mapped`), then re-time a channel with a
    clock of its own."""
    built: dict[str, Assembled | None] = {}
    for topic, name in ACCEL_TOPICS.items():
        if len(col.blocks[topic]):
            a = assemble_channel(
                name, col.blocks[topic], lambda msg, t_ns, _n=name: pending.append((_n, msg, t_ns)))
            col.blocks[topic] = BlockLog()  # release the blocks once assembled
            # a clean channel's flags freed before the next channel is assembled
            built[name] = None if a is None else a.compact()
    if add_more is not None:
        add_more(built)
    place_far_channels(built, lambda ch, msg, t_ns: pending.append((ch, msg, t_ns)))
    return built


def correct_clock(col: Any, built: dict[str, Assembled | None], pending: Pending) -> None:
    """Take the counted channels' clock steps out of the speed samples, phase
    pulses, amplitude settings and pass events."""
    steps = clock_steps(list(built.values()))
    if not steps:
        return
    for attr, topic, what in (("speed_t_ns", SPEED_TOPIC, "speed sample(s)"),
                              ("phase_t_ns", PHASE_TOPIC, "phase pulse(s)"),
                              ("amplitude_t_ns", AMPLITUDE_TOPIC, "amplitude setting(s)")):
        if not len(getattr(col, attr)):
            continue
        t, applied = correct_uncounted(np.frombuffer(getattr(col, attr), dtype=np.int64), steps)
        for i, n, before, shift, names in applied:
            pending.append((topic, describe(n, what, shift, names, before), int(t[i])))
        setattr(col, attr, array("q", t.tobytes()))
    if col.passes:
        t, applied = correct_uncounted(np.array([p[0] for p in col.passes], np.int64), steps)
        for i, n, before, shift, names in applied:
            pending.append((PASS_TOPIC, describe(n, "pass event(s)", shift, names, before),
                            int(t[i])))
        col.passes = [(int(ti), p, e) for ti, (_, p, e) in zip(t, col.passes, strict=True)]


def drop_stray_speed(col: Any, spans: list[tuple[int, int]], pending: Pending) -> None:
    """Leave out speed samples timed far outside the accelerometer data (a bad clock)."""
    if not spans or not len(col.speed_t_ns):
        return
    t = np.frombuffer(col.speed_t_ns, dtype=np.int64)
    lo = min(a for a, _ in spans) - STRAY_S * 1e9
    hi = max(b for _, b in spans) + STRAY_S * 1e9
    stray = (t < lo) | (t > hi)
    if stray.any():
        pending.append((SPEED_TOPIC, f"{int(stray.sum())} speed sample(s) timed more than "
                        f"{STRAY_S:g} s outside the accelerometer data left out",
                        int(t[stray][0])))
        keep = ~stray
        col.speed_t_ns = array("q", t[keep].tobytes())
        col.speed_rpm = array("d", np.frombuffer(col.speed_rpm, dtype=np.float64)[keep].tobytes())


def missing(rec: Recording, topic: str) -> None:
    """A channel with no message on ``topic`` (the contract's, or the one an input
    mapping names): missing over the whole log, from t = 0."""
    rec.warn("missing channel: no messages in the whole log (from its start)", topic, 0.0)


def speed_series(col: Any, t0_ns: int, rec: Recording) -> SpeedSeries | None:
    """The pickup's samples in time order; NaN/null ones NaN (values beyond the
    pickup's reach are masked later, by :mod:`pipeline.io.limits`, once the machine is known)."""
    if not len(col.speed_t_ns):
        missing(rec, SPEED_TOPIC)
        return None
    t_ns = np.frombuffer(col.speed_t_ns, dtype=np.int64)
    rpm = np.frombuffer(col.speed_rpm, dtype=np.float64).copy()
    t_s = (t_ns - t0_ns) / 1e9
    if np.any(np.diff(t_s) < 0):
        n_back = int(np.count_nonzero(np.diff(t_s) < 0))
        rec.warn(f"{n_back} speed sample(s) out of time order; sorted", SPEED_TOPIC,
                 float(t_s[1:][np.diff(t_s) < 0][0]))
        order = np.argsort(t_s, kind="stable")
        t_s, rpm = t_s[order], rpm[order]
    bad = np.isnan(rpm)
    if bad.any():
        rec.warn(f"{int(bad.sum())} invalid speed sample(s) (NaN/null)", SPEED_TOPIC,
                 float(t_s[bad][0]))
    return SpeedSeries(t_s, rpm)


def phase_pulses(col: Any, t0_ns: int, rec: Recording, topic: str) -> np.ndarray | None:
    """The phase pulse instants (s from ``t0_ns``), checked (:mod:`pipeline.io.pulses`); None
    when the log has no pulse channel."""
    if not len(col.phase_t_ns):
        if col.phase_seen:
            rec.warn("phase pulse channel without a readable pulse: the tracker uses the "
                     "speed alone", topic, 0.0)
        return None
    t_s = (np.frombuffer(col.phase_t_ns, dtype=np.int64) - t0_ns) / 1e9
    return checked_pulses(t_s, rec, topic, rec.t_end_s)


def amplitude_series(col: Any, t0_ns: int, rec: Recording, topic: str
                     ) -> AmplitudeSeries | None:
    """The amplitude settings (s from ``t0_ns``), checked (:mod:`pipeline.io.amplitude`):
    bad moments and entries timed far outside the file's data left out; None
    when the log has none."""
    if not len(col.amplitude_t_ns):
        return None
    t_s = (np.frombuffer(col.amplitude_t_ns, dtype=np.int64) - t0_ns) / 1e9
    m0r = np.frombuffer(col.amplitude_m0r_kgm, dtype=np.float64)
    return checked_amplitude(t_s, m0r, rec, topic, rec.t_end_s)


def markers(col: Any, t0_ns: int, rec: Recording) -> list[PassMarker]:
    """The pass events, in time order; those timed far outside the file's data
    (more than ``STRAY_S``) or malformed are ignored, with a warning."""
    out = []
    end_s = rec.t_end_s
    stray = [(t_ns - t0_ns) / 1e9 for t_ns, _, _ in col.passes
             if not -STRAY_S <= (t_ns - t0_ns) / 1e9 <= end_s + STRAY_S]
    if stray:
        rec.warn(f"{len(stray)} pass event(s) timed more than {STRAY_S:g} s outside the "
                 f"file's data (0 to {end_s:.3f} s) ignored", PASS_TOPIC, stray[0])
    for t_ns, pass_no, event in sorted(col.passes):
        t_s = (t_ns - t0_ns) / 1e9
        if not -STRAY_S <= t_s <= end_s + STRAY_S:
            continue
        if event not in ("start", "end") or pass_no < 1:
            rec.warn(f"pass event {event!r} for pass {pass_no} ignored (expected 'start' or "
                     "'end', pass >= 1)", PASS_TOPIC, t_s)
            continue
        out.append(PassMarker(t_s, pass_no, event))
    return out


def pad_truncated(rec: Recording) -> None:
    """Extend the channels cut earliest to the end of the longest one, flagged
    ``FLAG_TRUNCATED`` (NaN), so all channels cover the same span after a cut.

    A channel ending more than ``STRAY_S`` before the others did not stop at the
    cut, and padding never holds more samples than were read (damaged times or
    rates must not allocate): such a channel is left as it is, with a warning.
    """
    if not rec.channels:
        return
    end = max(c.t_end_s for c in rec.channels.values())
    budget = sum(len(c) for c in rec.channels.values())
    for name, ch in rec.channels.items():
        n_more = int(round((end - ch.t_end_s) * ch.rate_hz))
        if n_more > budget or end - ch.t_end_s > STRAY_S:
            rec.warn(f"channel ends {end - ch.t_end_s:.3f} s before the others: not "
                     "padded to the cut", name, ch.t_end_s)
            continue
        if n_more > 0:
            rec.channels[name] = dataclasses.replace(
                ch, values=np.concatenate([ch.values, np.full(n_more, np.nan, np.float32)]),
                flags=np.concatenate([ch.flags, np.full(n_more, FLAG_TRUNCATED, np.uint8)]))

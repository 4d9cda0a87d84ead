"""Accelerometer blocks to one uniform channel: gaps, masks, conflicts.

A logger sends a channel as blocks (``t0_ns``, ``rate_hz``, ``samples``,
``seq``). :mod:`.placement` decides where each block goes on the channel's
uniform grid (by its counter, checked against its time); here the samples
are copied onto the grid and masked:

- gaps are ``FLAG_DROPPED`` (NaN);
- NaN samples are ``FLAG_NAN``; infinite ones ``FLAG_ABSURD``, as
  :mod:`.limits` later masks every value beyond the sensor's reach;
- samples at the channel's extreme value (its rail) are ``FLAG_CLIPPED`` when
  they form runs of 3 or more, or, however short each flat top, when the rail
  is met at 32 or more cycle peaks (:mod:`.clip`);
- blocks two publishers of the topic sent with the same counter and time but
  different samples are ``FLAG_CONFLICT``: the data cannot tell which reading
  is the sensor's, so neither is used.

Every case is counted and reported through ``warn(message, t_ns)``, always
with an epoch time.

Memory: a channel's samples wait in a :class:`.blocklog.BlockLog` (float32 chunks); the
channel's arrays are written front to back while the chunks already copied are
freed, and NaN, gaps and clipping are found a piece at a time, so assembling
holds little more than the channel's own arrays.
"""

from __future__ import annotations

from array import array
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from ..recording import (
    ACCEL_TOPICS,
    FLAG_ABSURD,
    FLAG_CLIPPED,
    FLAG_CONFLICT,
    FLAG_DROPPED,
    FLAG_NAN,
    Channel,
    iso_time,
)
from .blocklog import BlockLog
from .clip import clip_mask, clip_runs, runs
from .placement import Placement, Warn, place_blocks

#: Gaps reported one by one before only the total is given.
GAPS_LISTED = 5
#: Samples scanned at once for NaN and clipping (bounds the temporaries).
SCAN_SAMPLES = 1 << 20

__all__ = ["Assembled", "BlockLog", "assemble_channel", "clip_mask", "clip_runs", "runs"]


@dataclass(frozen=True)
class Assembled:
    """A channel on its uniform grid, timed in epoch nanoseconds.

    ``clock_steps``, ``anchor``, ``nominal`` and ``seq_range`` are those of
    its :class:`.placer.Placement`: what the channels without a counter,
    and a channel whose clock is far off, are placed by.
    """

    name: str
    origin_ns: int  # epoch time of sample 0
    rate_hz: float
    values: np.ndarray  # float32, NaN where invalid
    flags: np.ndarray  # uint8 FLAG_* bits
    sensor: str = ""
    clock_steps: tuple[tuple[int, int], ...] = ()
    anchor: tuple[int, int] | None = None
    nominal: int = 0
    seq_range: tuple[int, int] = field(default=(0, 0))

    @property
    def end_ns(self) -> int:
        """Epoch time just after the last sample."""
        return self.origin_ns + round(self.values.size * 1e9 / self.rate_hz)

    def compact(self) -> Assembled:
        """This channel, its flags a read-only view of one zero byte when no
        sample is flagged (else itself), as :meth:`Channel.compact
        <pipeline.recording.Channel.compact>` does: done as soon as a channel
        is assembled, so a clean channel's flags are not held while the next
        channel is assembled."""
        if self.flags.any():
            return self
        return replace(self, flags=np.broadcast_to(np.uint8(0), self.flags.shape))

    def channel(self, t_zero_ns: int) -> Channel:
        """The :class:`Channel`, its time counted from ``t_zero_ns``."""
        return Channel(self.name, (self.origin_ns - t_zero_ns) / 1e9, self.rate_hz,
                       self.values, self.flags, sensor=self.sensor)


def assemble_channel(name: str, log: BlockLog, warn: Warn) -> Assembled | None:
    """One uniform channel from the blocks of one accelerometer topic.

    The blocks' samples are freed as they are placed (``log`` holds none
    afterwards), so the channel's blocks and its arrays are never held in full
    together.

    Parameters
    ----------
    name : str
        Channel name (``drum_accel``, ...).
    log : BlockLog
        Blocks in file order.
    warn : callable
        ``warn(message, t_ns)`` records a problem at an epoch time (ns).

    Returns
    -------
    Assembled or None
        None when no block is usable (a warning says why).
    """
    if not len(log):
        return None
    placed, rate = place_blocks(log, warn)
    if placed is None:
        log.release()
        return None
    conflicts = _conflicts(log, placed)
    origin = placed.origin_ns

    def at(i: int) -> int:
        return origin + round(i * 1e9 / rate)

    values, flags, gaps, nans, infs, rails = _fill(log, placed.blocks, placed.index)
    _report_gaps(gaps, at, warn)
    if nans[0]:
        warn(f"{nans[0]} NaN/null sample(s) masked", at(nans[1]))
    if infs[0]:
        warn(f"{infs[0]} infinite sample(s) (absurd values, beyond any sensor's range) masked",
             at(infs[1]))
    _refuse_conflicts(name, conflicts, values, flags, at, warn)
    clip = clip_runs(values, flags, rails, SCAN_SAMPLES)
    if clip:
        for s, e in clip:
            flags[s:e] |= FLAG_CLIPPED
        hit = sorted({float(values[s]) for s, _ in clip})
        span = (f"from {iso_time(at(clip[0][0]), 0.0)} to {iso_time(at(clip[-1][1] - 1), 0.0)}"
                f", {len(clip)} flat top(s) of {min(e - s for s, e in clip)} to "
                f"{max(e - s for s, e in clip)} sample(s)")
        warn(f"{sum(e - s for s, e in clip)} sample(s) clipped at the rail "
             f"({', '.join(f'{r:g}' for r in hit)} m/s^2) masked, {span}", at(clip[0][0]))
    return Assembled(name, origin, rate, values, flags, log.sensor,
                     tuple(placed.clock_steps), placed.anchor, placed.nominal,
                     placed.seq_range)


def _conflicts(log: BlockLog, placed: Placement) -> list[tuple[int, int, int, int]]:
    """``(grid start, grid end, publisher of the placed block, of its copy)`` of
    each differing copy, taken before the blocks are freed."""
    return [(i, i + log.size[pk], log.source[pk], log.source[k])
            for i, pk, k in placed.conflicts]


def _refuse_conflicts(name: str, conflicts: list[tuple[int, int, int, int]],
                      values: np.ndarray, flags: np.ndarray, at: Callable[[int], int],
                      warn: Warn) -> None:
    """Mask the spans where two publishers disagree, one warning per pair of them."""
    by_pair: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for s, e, a, b in conflicts:
        by_pair.setdefault((min(a, b), max(a, b)), []).append((s, e))
    topic = next((t for t, n in ACCEL_TOPICS.items() if n == name), name)
    for (a, b), spans in by_pair.items():
        for s, e in spans:
            values[s:e] = np.nan
            flags[s:e] |= FLAG_CONFLICT
        who = (f"MCAP channels {a} and {b} both publish {topic} and" if a != b
               else f"MCAP channel {a} publishes {topic} twice,")
        first, last = min(s for s, _ in spans), max(e for _, e in spans)
        warn(f"{who} disagree on {len(spans)} block(s) with the same counter and time, "
             f"from {iso_time(at(first), 0.0)} to {iso_time(at(last), 0.0)} "
             f"({(at(last) - at(first)) / 1e9:.3f} s): the data cannot tell which "
             "reading is the sensor's, so both are refused there (masked)", at(first))


def _fill(log: BlockLog, placed_k: array, placed_i: array):
    """The channel's values and flags from the placed blocks, freeing the blocks.

    Written front to back (the arrays are taken page by page as the blocks'
    chunks are freed); gaps are NaN and ``FLAG_DROPPED``, NaN samples
    ``FLAG_NAN``, infinite ones NaN and ``FLAG_ABSURD``. Returns ``(values,
    flags, gaps, [NaN count, first], [infinite count, first], (largest,
    smallest) finite value)``, ``gaps`` as (start, end) runs.
    """
    k = np.frombuffer(placed_k, dtype=np.int64)
    dst = np.frombuffer(placed_i, dtype=np.int64)
    size = np.frombuffer(log.size, dtype=np.int64)[k]
    src = np.frombuffer(log.start, dtype=np.int64)[k]
    n_total = int(dst[-1] + size[-1])
    values = np.empty(n_total, dtype=np.float32)
    flags = np.empty(n_total, dtype=np.uint8)
    # runs of blocks back to back both in the log and on the grid: one copy each
    first = np.flatnonzero(np.r_[True, (src[1:] != src[:-1] + size[:-1])
                                 | (dst[1:] != dst[:-1] + size[:-1])])
    last = np.r_[first[1:], k.size] - 1
    run_src, run_dst = src[first], dst[first]
    run_len = dst[last] + size[last] - run_dst
    # a chunk may go once no later run reads from it
    still_needed = np.minimum.accumulate(run_src[::-1])[::-1]
    gaps: list[tuple[int, int]] = []
    nans, infs = [0, -1], [0, -1]  # count and first index of NaN and infinite samples
    hi, lo = -np.inf, np.inf
    end = 0
    for r in range(first.size):
        later = int(still_needed[r + 1]) if r + 1 < first.size else n_total + log.n_samples
        d0 = int(run_dst[r])
        if d0 > end:
            values[end:d0] = np.nan
            flags[end:d0] = FLAG_DROPPED
            gaps.append((end, d0))
        s0 = int(run_src[r])
        for off, v in log.pieces(s0, s0 + int(run_len[r]), SCAN_SAMPLES):
            d = d0 + off - s0
            values[d:d + v.size] = v
            flags[d:d + v.size] = 0
            ok = np.isfinite(v)
            if not ok.all():
                nan = np.isnan(v)
                for bad, flag, tally in ((np.flatnonzero(nan) + d, FLAG_NAN, nans),
                                         (np.flatnonzero(~ok & ~nan) + d, FLAG_ABSURD, infs)):
                    values[bad] = np.nan
                    flags[bad] = flag
                    if bad.size and not tally[0]:
                        tally[1] = int(bad[0])
                    tally[0] += bad.size
            hi = max(hi, float(np.max(v, where=ok, initial=-np.inf)))
            lo = min(lo, float(np.min(v, where=ok, initial=np.inf)))
            log.release(min(later, off + v.size))
        end = d0 + int(run_len[r])
    log.release()
    return values, flags, gaps, nans, infs, (hi, lo)


def _report_gaps(gaps: list[tuple[int, int]], at: Callable[[int], int], warn: Warn) -> None:
    """The dropped stretches: the first ``GAPS_LISTED`` one by one, then the total."""
    for s, e in gaps[:GAPS_LISTED]:
        warn(f"{e - s} sample(s) ({(at(e) - at(s)) / 1e9:.3f} s) dropped (gap in the block "
             "counter or in time), masked", at(s))
    if len(gaps) > GAPS_LISTED:
        warn(f"{len(gaps)} gaps in all, {sum(e - s for s, e in gaps)} sample(s) dropped, "
             "masked", at(gaps[0][0]))

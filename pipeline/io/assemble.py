"""Accelerometer blocks to one uniform channel: placement, gaps, masks.

A logger sends a channel as blocks (``t0_ns``, ``rate_hz``, ``samples``,
``seq``). The channel's grid starts at the first good block's ``t0_ns`` at
its ``rate_hz``. Each block is placed by its block counter, checked against its
timestamp:

- a gap in ``seq``, or in time, leaves samples flagged ``FLAG_DROPPED`` (NaN);
- a timestamp that disagrees with a contiguous counter for one block (a clock
  glitch) is repaired from the counter; a lasting forward step with no gap in
  the counter is taken as a gap (the logger paused); a lasting backward step is
  repaired from the counter (the clock was set back);
- a block repeating an earlier ``seq`` at the same time is a duplicate and is
  dropped;
- gaps are filled only up to a budget tied to the samples read
  (``FILL_FACTOR``, ``MAX_FILL_SAMPLES``); beyond it, blocks are placed after
  the previous one;
- blocks whose ``rate_hz`` is not finite, outside ``MIN_RATE_HZ`` to
  ``MAX_RATE_HZ``, or differs from the channel's, are dropped;
- NaN samples are flagged ``FLAG_NAN``; runs of 3 or more samples at the
  channel's extreme value (its rail) are flagged ``FLAG_CLIPPED``.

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
from dataclasses import dataclass

import numpy as np

from ..recording import FLAG_CLIPPED, FLAG_DROPPED, FLAG_NAN, Channel
from .blocklog import BlockLog

#: Longest gap filled with dropped samples; a longer jump is not believed
#: (it would cost memory for nothing but NaN).
MAX_GAP_S = 3600.0
#: Sample rates believed (Hz): times are in whole ns, so a period under 1 ns
#: cannot be timed, and below 1 Hz no block is an accelerometer's.
MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 1e9
#: Dropped samples a channel's gaps may add in all: this many times the samples
#: read, or ``MAX_FILL_SAMPLES`` if more, so that a small damaged file (a huge
#: ``rate_hz`` with far-apart counters) cannot fill gigabytes with NaN.
FILL_FACTOR = 4
MAX_FILL_SAMPLES = 1 << 24
#: Blocks whose timestamps fix a channel's time origin (by their median).
ORIGIN_BLOCKS = 21
#: Shortest run at the extreme value taken as clipping.
CLIP_RUN = 3
#: Gaps reported one by one before only the total is given.
GAPS_LISTED = 5
#: Samples scanned at once for NaN and clipping (bounds the temporaries).
SCAN_SAMPLES = 1 << 20

Warn = Callable[[str, int | None], None]  # (message, epoch ns or None)

__all__ = ["Assembled", "BlockLog", "assemble_channel", "clip_mask", "clip_runs", "runs"]


def _good_blocks(log: BlockLog, name: str, warn: Warn) -> tuple[array, float]:
    """Indices of blocks with the channel's rate; the rate (Hz)."""
    rate = np.frombuffer(log.rate_hz, dtype=np.float64) if len(log) else np.zeros(0)
    ok = np.isfinite(rate) & (rate >= MIN_RATE_HZ) & (rate <= MAX_RATE_HZ)
    bad = np.flatnonzero(~ok)
    if bad.size:
        warn(f"{bad.size} block(s) with a sample rate that is not positive "
             f"(or outside {MIN_RATE_HZ:g} to {MAX_RATE_HZ:g} Hz; "
             f"rate_hz={log.rate_hz[bad[0]]!r}) dropped", log.t0_ns[bad[0]])
    if not ok.any():
        return [], float("nan")
    ref = float(rate[np.flatnonzero(ok)[0]])
    same = ok & np.isclose(rate, ref, rtol=1e-6, atol=0.0)
    other = np.flatnonzero(ok & ~same)
    if other.size:
        warn(f"sample rate changes from {ref!r} Hz to {log.rate_hz[other[0]]!r} Hz: "
             f"{other.size} block(s) at another rate dropped", log.t0_ns[other[0]])
    sizes = np.frombuffer(log.size, dtype=np.int64)
    empty = np.flatnonzero(same & (sizes == 0))
    if empty.size:
        warn(f"{empty.size} empty block(s) ignored", log.t0_ns[empty[0]])
    return _indices(np.flatnonzero(same & (sizes > 0))), ref


def _indices(idx: np.ndarray) -> array:
    """Block indices as an ``array('q')``: compact, and indexing gives Python ints."""
    return array("q", np.asarray(idx, dtype=np.int64).tobytes())


def _in_counter_order(log: BlockLog, keep: array, warn: Warn) -> array:
    """Blocks sorted by their counter when they arrived out of order.

    Only when the counter and the timestamps agree on that order (a late
    block, not a counter reset), so a restarted logger keeps its file order.
    """
    kept = np.frombuffer(keep, dtype=np.int64)
    seq = np.frombuffer(log.seq, dtype=np.uint64)[kept]
    if seq.size < 2 or np.all(seq[1:] >= seq[:-1]):
        return keep
    order = np.argsort(seq, kind="stable")
    t = np.frombuffer(log.t0_ns, dtype=np.int64)[kept][order]
    if np.all(np.diff(t) >= 0):
        moved = int(np.count_nonzero(order != np.arange(order.size)))
        warn(f"{moved} block(s) arrived out of order; put back in counter order",
             log.t0_ns[keep[int(np.flatnonzero(order != np.arange(order.size))[0])]])
        return _indices(kept[order])
    return keep


def _origin(log: BlockLog, keep: array, ns_per_sample: float, seq_known: bool,
            nominal: int, tol: int) -> tuple[int, bool]:
    """Epoch time of grid sample 0, and whether the first block's own time is off.

    The first block's time stands when the origin implied by one of the next two
    blocks agrees with it; otherwise it is a glitch and the origin is the median
    of those the following blocks imply, so that one bad first timestamp cannot
    shift the whole channel.
    """
    first = keep[:ORIGIN_BLOCKS]
    k0 = first[0]
    implied, before = [], 0
    for j, k in enumerate(first):
        steps = before
        if seq_known:
            # Samples of the blocks read, plus a nominal block per counter value lost
            # (exact for blocks of unequal length); a counter going back falls back
            # to the counter alone.
            lost = (log.seq[k] - log.seq[k0]) - j
            steps = before + lost * nominal if lost >= 0 else (
                (log.seq[k] - log.seq[k0]) * nominal)
        # Integer nanoseconds: an epoch time in float64 is only good to 256 ns.
        implied.append(log.t0_ns[k] - round(steps * ns_per_sample))
        before += log.size[k]
    own = log.t0_ns[k0]
    if len(implied) == 1 or any(abs(own - o) <= tol * ns_per_sample for o in implied[1:3]):
        return own, False
    return own + round(float(np.median(np.array(implied[1:]) - own))), True


def _disagreement(log: BlockLog, keep: array, j: int, pk: int, nxt: int, si: int, ti: int,
                  dseq: int, offset: int, nominal: int, tol: int, max_gap: int,
                  t_idx: Callable[[int], int]) -> tuple[str, int | None]:
    """Where block ``keep[j]`` goes when its counter and its timestamp disagree.

    The next block decides: if it agrees with the previous block on both counter
    and time, the timeline is intact and block ``j`` alone is off (its timestamp
    if its counter fits between its neighbours, else its counter); otherwise the
    clock stepped at block ``j``. Returns the case and the index (None for a
    lasting step back, which follows the counter).
    """
    nk = keep[j + 1] if j + 1 < len(keep) else None
    if nk is None:
        return "glitch", si
    dn = log.seq[nk] - log.seq[pk]
    tn = t_idx(nk) - offset
    if dn >= 1 and abs(nxt + (dn - 1) * nominal - tn) <= tol:
        if dseq < dn:
            return "glitch", si
        return "seq", (ti if nxt <= ti <= tn else nxt)
    if dseq == 1 and si < ti <= si + max_gap:
        return "step", ti  # logger paused: a gap in time
    return "back", None


def _by_counter(seq: int, ref_seq: int, ref_end: int, ti: int, nxt: int, nominal: int,
                tol: int) -> int | None:
    """Index from the counter, relative to a reference block ending at ``ref_end``,
    when the timestamp agrees; else None."""
    d = seq - ref_seq
    if d < 1:
        return None
    si = ref_end + (d - 1) * nominal
    if abs(ti - si) <= 1 and si >= nxt:
        return si if d == 1 else max(ti, nxt)
    if d > 1 and abs(ti - si) <= tol and ti >= nxt:
        return ti  # lost blocks: their length comes from time
    return None


def _place(log: BlockLog, keep: array, rate: float, warn: Warn) -> tuple[array, array, int]:
    """Grid index of each kept block (duplicates removed), and the grid origin (ns)."""
    kept = np.frombuffer(keep, dtype=np.int64)
    seqs = np.sort(np.frombuffer(log.seq, dtype=np.uint64)[kept])
    seq_known = bool(seqs[0] != seqs[-1])  # proto3 leaves a missing counter at 0
    # only a counter value met more than once can mark a duplicate
    repeated = {int(q) for q in np.unique(seqs[1:][seqs[1:] == seqs[:-1]])}
    lengths = np.frombuffer(log.size, dtype=np.int64)[kept]
    # A logger's block length: the most common one, the longer on a tie (a short
    # last block must not set it when there are only a few blocks).
    sizes, counts = np.unique(lengths, return_counts=True)
    nominal = int(sizes[counts == counts.max()].max())
    tol = max(1, nominal // 2)
    ns_per_sample = 1e9 / rate
    max_gap = int(MAX_GAP_S * rate)
    origin, first_off = _origin(log, keep, ns_per_sample, seq_known, nominal, tol)
    if first_off:
        warn("first block's timestamp off the grid of the blocks after it; repaired",
             log.t0_ns[keep[0]])

    def t_idx(k: int) -> int:
        return round((log.t0_ns[k] - origin) / ns_per_sample)

    placed_k = array("q", [keep[0]])
    placed_i = array("q", [0])
    seen: dict[int, int] = ({log.seq[keep[0]]: log.t0_ns[keep[0]]}
                            if log.seq[keep[0]] in repeated else {})
    trusted = (keep[0], 0)  # last block whose counter agreed with the timeline
    last_trusted = True
    counts = dict.fromkeys(("dup", "glitch", "seq", "step", "back", "reset", "huge", "fill"), 0)
    fill_left = max(FILL_FACTOR * int(lengths.sum()), MAX_FILL_SAMPLES)
    first: dict[str, int] = {}

    def note(kind: str, k: int) -> None:
        counts[kind] += 1
        first.setdefault(kind, log.t0_ns[k])

    offset = 0  # lasting shift of the block timestamps against the grid (samples)
    for j in range(1, len(keep)):
        k = keep[j]
        seq = log.seq[k]
        if seq_known and seq in seen and abs(log.t0_ns[k] - seen[seq]) < tol * ns_per_sample:
            note("dup", k)
            continue
        pk, pi = placed_k[-1], placed_i[-1]
        nxt = pi + log.size[pk]
        ti = t_idx(k) - offset
        idx, ok = None, True
        if seq_known:
            idx = _by_counter(seq, log.seq[pk], nxt, ti, nxt, nominal, tol)
            if idx is None and not last_trusted:
                tk, tidx = trusted
                idx = _by_counter(seq, log.seq[tk], tidx + log.size[tk], ti, nxt, nominal, tol)
            dseq = seq - log.seq[pk]
            if idx is not None:
                pass
            elif dseq >= 1 and (dseq - 1) * nominal > max_gap:
                note("huge", k)
                idx, ok = (ti if nxt <= ti <= nxt + max_gap else nxt), False
            elif dseq >= 1:
                si = nxt + (dseq - 1) * nominal
                kind, idx = _disagreement(log, keep, j, pk, nxt, si, ti, dseq, offset,
                                          nominal, tol, max_gap, t_idx)
                note(kind, k)
                ok = kind != "seq"
                if idx is None:  # a lasting step back of the clock: follow the counter
                    offset += ti - si
                    idx = si
            else:
                note("reset", k)  # counter went back: place by time
                ok = False
        if idx is None:
            if ti > nxt + tol and ti - nxt <= max_gap:
                idx = ti
            elif ti < nxt - tol:
                note("back", k)
                offset += ti - nxt
                idx = nxt
            else:
                if ti > nxt + tol:
                    note("huge", k)
                idx = nxt
        if idx - nxt > fill_left:
            note("fill", k)
            idx, ok = nxt, False
        fill_left -= max(0, idx - nxt)
        placed_k.append(k)
        placed_i.append(idx)
        if seq in repeated:
            seen[seq] = log.t0_ns[k]
        last_trusted = ok
        if ok:
            trusted = (k, idx)

    msgs = {
        "dup": "duplicate block(s) (same seq and time) dropped",
        "glitch": "block timestamp(s) off the block counter's grid, repaired from the counter",
        "seq": "block counter value(s) off between good neighbours; placed by time",
        "step": "forward jump(s) of the clock with no gap in the block counter: "
                "taken as a pause in logging (samples marked dropped)",
        "back": "timestamp(s) stepping backwards; blocks placed by the counter or after "
                "the previous one",
        "reset": "block counter going backwards; blocks placed by their timestamps",
        "fill": "gap(s) beyond what the channel's data can hold as dropped samples not "
                "believed; blocks placed after the previous one",
        "huge": f"jump(s) of more than {MAX_GAP_S:.0f} s not believed; blocks placed "
                "after the previous one",
    }
    for kind, n in counts.items():
        if n:
            warn(f"{n} {msgs[kind]}", first[kind])
    return placed_k, placed_i, origin


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the runs of True in ``mask``."""
    padded = np.zeros(mask.size + 2, dtype=np.int8)  # int8 keeps the temporaries small
    padded[1:-1] = mask
    d = np.diff(padded)
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _rail_runs(values: np.ndarray, valid_of: Callable[[int, int], np.ndarray], rail: float,
               piece: int | None = None) -> list[tuple[int, int]]:
    """Runs of >= ``CLIP_RUN`` valid samples equal to ``rail``, scanned a piece at a time.

    ``valid_of(a, b)`` gives the validity of samples ``a:b``. A run crossing
    a piece boundary is joined, so the runs are those of the whole channel.
    """
    out: list[tuple[int, int]] = []
    open_at: int | None = None  # start of a run reaching the end of the last piece
    n = values.size
    piece = piece or SCAN_SAMPLES
    for a in range(0, n, piece):
        b = min(n, a + piece)
        starts, ends = runs(valid_of(a, b) & (values[a:b] == rail))
        starts, ends = list(starts + a), list(ends + a)
        if open_at is not None:
            if starts and starts[0] == a:
                starts[0] = open_at
            else:
                starts.insert(0, open_at)
                ends.insert(0, a)
            open_at = None
        if ends and ends[-1] == b and b < n:
            open_at = starts.pop()
            ends.pop()
        out.extend((s, e) for s, e in zip(starts, ends, strict=True) if e - s >= CLIP_RUN)
    return out


def _rails(values: np.ndarray, valid_of: Callable[[int, int], np.ndarray],
           piece: int | None = None) -> tuple[float, float]:
    """Largest and smallest valid value (-inf, inf when none)."""
    hi, lo = -np.inf, np.inf
    piece = piece or SCAN_SAMPLES
    for a in range(0, values.size, piece):
        ok = valid_of(a, min(values.size, a + piece))
        v = values[a:a + piece]
        hi = max(hi, float(np.max(v, where=ok, initial=-np.inf)))
        lo = min(lo, float(np.min(v, where=ok, initial=np.inf)))
    return hi, lo


def clip_runs(values: np.ndarray, flags: np.ndarray,
              rails: tuple[float, float] | None = None) -> list[tuple[int, int]]:
    """Runs ``(start, end)`` of >= ``CLIP_RUN`` valid samples at the channel's
    largest or smallest valid value (its rails; a rail at 0 is not one), in order.

    Valid samples are those with ``flags == 0``; ``rails`` (largest, smallest)
    when already known. Scanned a piece at a time: no temporaries of the
    channel's length.
    """
    def valid_of(a: int, b: int) -> np.ndarray:
        return flags[a:b] == 0

    hi, lo = rails if rails is not None else _rails(values, valid_of)
    out: list[tuple[int, int]] = []
    for rail in sorted({hi, lo}):
        if np.isfinite(rail) and rail != 0.0:
            out.extend(_rail_runs(values, valid_of, rail))
    return sorted(out)


def clip_mask(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Samples in runs of >= ``CLIP_RUN`` at the channel's largest or smallest value."""
    out = np.zeros(values.size, dtype=bool)
    for s, e in clip_runs(values, np.where(valid, 0, 1).astype(np.uint8)):
        out[s:e] = True
    return out


@dataclass(frozen=True)
class Assembled:
    """A channel on its uniform grid, timed in epoch nanoseconds."""

    name: str
    origin_ns: int  # epoch time of sample 0
    rate_hz: float
    values: np.ndarray  # float32, NaN where invalid
    flags: np.ndarray  # uint8 FLAG_* bits
    sensor: str = ""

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
    keep, rate = _good_blocks(log, name, warn)
    if not keep:
        warn("no block with a usable sample rate: channel left out", log.t0_ns[0])
        log.release()
        return None
    keep = _in_counter_order(log, keep, warn)
    placed_k, placed_i, origin = _place(log, keep, rate, warn)

    def at(i: int) -> int:
        return origin + round(i * 1e9 / rate)

    values, flags, gaps, nan_count, nan_first, rails = _fill(log, placed_k, placed_i)
    _report_gaps(gaps, at, warn)
    if nan_count:
        warn(f"{nan_count} NaN/null sample(s) masked", at(nan_first))
    clip = clip_runs(values, flags, rails)
    if clip:
        for s, e in clip:
            flags[s:e] |= FLAG_CLIPPED
        hit = sorted({float(values[s]) for s, _ in clip})
        warn(f"{sum(e - s for s, e in clip)} sample(s) clipped at the rail "
             f"({', '.join(f'{r:g}' for r in hit)} m/s^2) masked", at(clip[0][0]))
    return Assembled(name, origin, rate, values, flags, log.sensor)


def _fill(log: BlockLog, placed_k: array, placed_i: array):
    """The channel's values and flags from the placed blocks, freeing the blocks.

    Written front to back (the arrays are taken page by page as the blocks'
    chunks are freed); gaps are NaN and ``FLAG_DROPPED``, non-finite samples
    NaN and ``FLAG_NAN``. Returns ``(values, flags, gaps, nan_count,
    nan_first, (largest, smallest) valid value)``, ``gaps`` as (start, end) runs.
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
    nan_count, nan_first = 0, -1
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
                bad = np.flatnonzero(~ok) + d
                values[bad] = np.nan
                flags[bad] = FLAG_NAN
                if not nan_count:
                    nan_first = int(bad[0])
                nan_count += bad.size
            hi = max(hi, float(np.max(v, where=ok, initial=-np.inf)))
            lo = min(lo, float(np.min(v, where=ok, initial=np.inf)))
            log.release(min(later, off + v.size))
        end = d0 + int(run_len[r])
    log.release()
    return values, flags, gaps, nan_count, nan_first, (hi, lo)


def _report_gaps(gaps: list[tuple[int, int]], at: Callable[[int], int], warn: Warn) -> None:
    """The dropped stretches: the first ``GAPS_LISTED`` one by one, then the total."""
    for s, e in gaps[:GAPS_LISTED]:
        warn(f"{e - s} sample(s) ({(at(e) - at(s)) / 1e9:.3f} s) dropped (gap in the block "
             "counter or in time), masked", at(s))
    if len(gaps) > GAPS_LISTED:
        warn(f"{len(gaps)} gaps in all, {sum(e - s for s, e in gaps)} sample(s) dropped, "
             "masked", at(gaps[0][0]))

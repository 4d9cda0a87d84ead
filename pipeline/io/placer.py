"""Placing one channel's blocks on its grid, block after block.

Each block is placed by its block counter, checked against its timestamp:

- a gap in ``seq``, or in time, leaves room for dropped samples;
- a timestamp that disagrees with a contiguous counter for one block (a clock
  glitch) is repaired from the counter; a lasting forward step with no gap in
  the counter is taken as a gap (the logger paused); a lasting backward step is
  repaired from the counter (the clock was set back), and the step is kept
  (:attr:`Placement.clock_steps`) so that the channels without a counter can be
  corrected from the same instant;
- a block repeating an earlier ``seq`` at the same time is a copy: identical
  copies are dropped; copies with other samples (two publishers of one topic
  that disagree) are kept as :attr:`Placement.conflicts`, so that the span is
  refused rather than one reading picked;
- gaps are filled only up to a budget tied to the samples read
  (``FILL_FACTOR``, ``MAX_FILL_SAMPLES``); beyond it, blocks are placed after
  the previous one.

The blocks that follow their predecessor exactly, as in a log without faults
throughout, are placed many at a time (:meth:`Placer.place_in_step`); the
others one by one (:meth:`Placer.place`), to the same result. Every case is
counted and reported through ``warn(message, t_ns)``, always with an epoch time.
"""

from __future__ import annotations

from array import array
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .blocklog import BlockLog

#: Longest gap filled with dropped samples; a longer jump is not believed
#: (it would cost memory for nothing but NaN).
MAX_GAP_S = 3600.0
#: Dropped samples a channel's gaps may add in all: this many times the samples
#: read, or ``MAX_FILL_SAMPLES`` if more, so that a small damaged file (a huge
#: ``rate_hz`` with far-apart counters) cannot fill gigabytes with NaN.
FILL_FACTOR = 4
MAX_FILL_SAMPLES = 1 << 24
#: Blocks whose timestamps fix a channel's time origin (by their median).
ORIGIN_BLOCKS = 21

Warn = Callable[[str, int | None], None]  # (message, epoch ns or None)

MESSAGES = {
    "dup": "duplicate block(s) (same seq, time and samples) dropped",
    "glitch": "block timestamp(s) off the block counter's grid, repaired from the counter",
    "seq": "block counter value(s) off between good neighbours; placed by time",
    "step": "forward jump(s) of the clock with no gap in the block counter: "
            "taken as a pause in logging (samples marked dropped)",
    "back": "timestamp(s) stepping backwards (the clock set back by up to {back_s:.3f} s); "
            "blocks placed by the counter or after the previous one",
    "reset": "block counter going backwards; blocks placed by their timestamps",
    "fill": "gap(s) beyond what the channel's data can hold as dropped samples not "
            "believed; blocks placed after the previous one",
    "huge": f"jump(s) of more than {MAX_GAP_S:.0f} s not believed; blocks placed "
            "after the previous one",
}


@dataclass
class Placement:
    """The placed blocks of one channel.

    Attributes
    ----------
    blocks, index : array('q')
        Block index in the log and grid index of its first sample, in grid order.
    origin_ns : int
        Epoch time of grid sample 0.
    clock_steps : list of (int, int)
        Lasting steps of the clock repaired from the counter: the time the
        clock would have read (ns, in the clock's own reading before the step)
        and the step (ns, negative when the clock went back).
    conflicts : list of (int, int, int)
        Copies that disagree: grid index of the placed block, its block index,
        and the block index of the differing copy.
    anchor : (int, int) or None
        Counter value and grid index of the first placed block, when the
        channel has a counter.
    nominal : int
        The channel's usual block length (samples).
    """

    blocks: array
    index: array
    origin_ns: int
    clock_steps: list[tuple[int, int]] = field(default_factory=list)
    conflicts: list[tuple[int, int, int]] = field(default_factory=list)
    anchor: tuple[int, int] | None = None
    nominal: int = 0
    seq_range: tuple[int, int] = (0, 0)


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


class Placer:
    """Placing one channel's blocks, block after block (see the module's rules)."""

    def __init__(self, log: BlockLog, keep: array, rate: float, warn: Warn) -> None:
        self.log, self.keep, self.warn = log, keep, warn
        kept = np.frombuffer(keep, dtype=np.int64)
        seqs = np.sort(np.frombuffer(log.seq, dtype=np.uint64)[kept])
        self.seq_known = bool(seqs[0] != seqs[-1])  # proto3 leaves a missing counter at 0
        # only a counter value met more than once can mark a copy
        self.repeated = {int(q) for q in np.unique(seqs[1:][seqs[1:] == seqs[:-1]])}
        lengths = np.frombuffer(log.size, dtype=np.int64)[kept]
        # A logger's block length: the most common one, the longer on a tie (a short
        # last block must not set it when there are only a few blocks).
        sizes, counts = np.unique(lengths, return_counts=True)
        self.nominal = int(sizes[counts == counts.max()].max())
        self.tol = max(1, self.nominal // 2)
        self.ns_per_sample = 1e9 / rate
        self.max_gap = int(MAX_GAP_S * rate)
        self.origin, first_off = _origin(log, keep, self.ns_per_sample, self.seq_known,
                                         self.nominal, self.tol)
        if first_off:
            warn("first block's timestamp off the grid of the blocks after it; repaired",
                 log.t0_ns[keep[0]])
        k0 = keep[0]
        self.out = Placement(array("q", [k0]), array("q", [0]), self.origin,
                             anchor=(log.seq[k0], 0) if self.seq_known else None,
                             nominal=self.nominal, seq_range=(int(seqs[0]), int(seqs[-1])))
        self.seen: dict[int, tuple[int, int]] = ({log.seq[k0]: (k0, 0)}
                                                 if log.seq[k0] in self.repeated else {})
        self.trusted = (k0, 0)  # last block whose counter agreed with the timeline
        self.last_trusted = True
        self.counts = dict.fromkeys(MESSAGES, 0)
        self.first: dict[str, int] = {}
        self.fill_left = max(FILL_FACTOR * int(lengths.sum()), MAX_FILL_SAMPLES)
        self.offset = 0  # lasting shift of the block timestamps against the grid (samples)
        self.back_ns = 0  # the largest step back of the clock

    def t_idx(self, k: int) -> int:
        return round((self.log.t0_ns[k] - self.origin) / self.ns_per_sample)

    def note(self, kind: str, k: int, t_ns: int | None = None) -> None:
        """Count a case at block ``k``; its time is the block's own unless given."""
        self.counts[kind] += 1
        self.first.setdefault(kind, self.log.t0_ns[k] if t_ns is None else t_ns)

    def run(self) -> Placement:
        j, n = 1, len(self.keep)
        while j < n:
            j = self.place_in_step(j)
            if j < n:
                self.place(j)
                j += 1
        for kind, n in self.counts.items():
            if n:
                self.warn(f"{n} {MESSAGES[kind].format(back_s=self.back_ns / 1e9)}",
                          self.first[kind])
        return self.out

    def place_in_step(self, j: int) -> int:
        """Place at once the blocks from ``keep[j]`` on that :meth:`place` would put
        right after their predecessor with nothing to note (the counter one up,
        not a repeated value, the timestamp within a sample of the grid; without
        a counter, within ``tol``), as a log without faults is throughout.
        Returns the first ``j`` left to :meth:`place`."""
        log, n, width = self.log, len(self.keep), 64
        if max(abs(self.origin), abs(self.offset)) >= 1 << 62:
            return j  # a damaged counter's far origin: int64 arithmetic would overflow
        keep = np.frombuffer(self.keep, dtype=np.int64)
        size = np.frombuffer(log.size, dtype=np.int64)
        t0 = np.frombuffer(log.t0_ns, dtype=np.int64)
        seq = np.frombuffer(log.seq, dtype=np.uint64)
        repeated = np.array(sorted(self.repeated), np.uint64)
        while j < n:
            ks = keep[j:j + width]
            pk, pi = self.out.blocks[-1], self.out.index[-1]
            idx = pi + np.cumsum(np.concatenate([[size[pk]], size[ks[:-1]]]))
            # t_idx's arithmetic, vectorized: int ns difference over a float period
            off = np.rint((t0[ks] - self.origin) / self.ns_per_sample).astype(np.int64) \
                - self.offset - idx
            if self.seq_known:
                now, before = seq[ks], np.concatenate([[seq[pk]], seq[ks[:-1]]])
                # one up, without the wrap of unsigned arithmetic (max to 0 is a reset)
                good = (np.abs(off) <= 1) & (now > before) & (now - before == 1)
                if repeated.size:
                    good &= ~np.isin(now, repeated)
            else:
                good = np.abs(off) <= self.tol
            m = int(np.argmin(good)) if not good.all() else ks.size
            if m:
                self.out.blocks.extend(ks[:m].tolist())
                self.out.index.extend(idx[:m].tolist())
                self.trusted, self.last_trusted = (int(ks[m - 1]), int(idx[m - 1])), True
            j += m
            if m < ks.size:
                return j
            width *= 2
        return j

    def copy_of_placed(self, k: int) -> bool:
        """Whether block ``k`` repeats a placed block's counter and time (then handled:
        an identical copy is dropped, a differing one kept as a conflict)."""
        log, seq = self.log, self.log.seq[k]
        if not self.seq_known or seq not in self.seen:
            return False
        pk, pi = self.seen[seq]
        if abs(log.t0_ns[k] - log.t0_ns[pk]) >= self.tol * self.ns_per_sample:
            return False
        if log.size[k] == log.size[pk] and np.array_equal(log.samples(k), log.samples(pk),
                                                         equal_nan=True):
            self.note("dup", k)
        else:
            self.out.conflicts.append((pi, pk, k))
        return True

    def place(self, j: int) -> None:
        log, k = self.log, self.keep[j]
        if self.copy_of_placed(k):
            return
        pk, pi = self.out.blocks[-1], self.out.index[-1]
        nxt = pi + log.size[pk]
        ti = self.t_idx(k) - self.offset
        idx, ok = self.by_counter(j, k, pk, nxt, ti) if self.seq_known else (None, True)
        if idx is None:
            idx = self.by_time(k, nxt, ti)
        if idx - nxt > self.fill_left:
            self.note("fill", k)
            idx, ok = nxt, False
        self.fill_left -= max(0, idx - nxt)
        self.out.blocks.append(k)
        self.out.index.append(idx)
        if log.seq[k] in self.repeated:
            self.seen[log.seq[k]] = (k, idx)
        self.last_trusted = ok
        if ok:
            self.trusted = (k, idx)

    def by_counter(self, j: int, k: int, pk: int, nxt: int, ti: int) -> tuple[int | None, bool]:
        """Grid index of block ``k`` from its counter (None: place by time), and
        whether its counter agreed with the timeline."""
        log, nominal, tol = self.log, self.nominal, self.tol
        seq = log.seq[k]
        idx = _by_counter(seq, log.seq[pk], nxt, ti, nxt, nominal, tol)
        if idx is None and not self.last_trusted:
            tk, tidx = self.trusted
            idx = _by_counter(seq, log.seq[tk], tidx + log.size[tk], ti, nxt, nominal, tol)
        if idx is not None:
            return idx, True
        dseq = seq - log.seq[pk]
        if dseq >= 1 and (dseq - 1) * nominal > self.max_gap:
            self.note("huge", k)
            return (ti if nxt <= ti <= nxt + self.max_gap else nxt), False
        if dseq < 1:
            self.note("reset", k)  # counter went back: place by time
            return None, False
        si = nxt + (dseq - 1) * nominal
        kind, idx = _disagreement(log, self.keep, j, pk, nxt, si, ti, dseq, self.offset,
                                  nominal, tol, self.max_gap, self.t_idx)
        if idx is None:  # a lasting step back of the clock: follow the counter
            self.note(kind, k, self.clock_back(si, ti))
            idx = si
        else:
            self.note(kind, k)
        return idx, kind != "seq"

    def by_time(self, k: int, nxt: int, ti: int) -> int:
        if ti > nxt + self.tol and ti - nxt <= self.max_gap:
            return ti
        if ti < nxt - self.tol:
            self.note("back", k, self.clock_back(nxt, ti))
            return nxt
        if ti > nxt + self.tol:
            self.note("huge", k)
        return nxt

    def clock_back(self, expected: int, got: int) -> int:
        """The clock stepped back: a block due at grid index ``expected`` reads ``got``.

        Returns the block's time on the channel's timeline (epoch ns).
        """
        before = self.origin + round((expected + self.offset) * self.ns_per_sample)
        step = round((got - expected) * self.ns_per_sample)
        self.out.clock_steps.append((before, step))
        self.back_ns = max(self.back_ns, -step)
        self.offset += got - expected
        return self.origin + round(expected * self.ns_per_sample)

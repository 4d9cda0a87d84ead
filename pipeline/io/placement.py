"""Where each accelerometer block goes on its channel's uniform grid.

:func:`place_blocks` first chooses and orders the blocks of a channel:

- blocks whose ``rate_hz`` is not finite, outside ``MIN_RATE_HZ`` to
  ``MAX_RATE_HZ``, or differs from the channel's, are dropped, and so are
  empty blocks;
- blocks that arrived out of counter order are put back in it when their
  timestamps agree (a late block, not a counter reset);

then places them by their counter, checked against their timestamps
(:mod:`pipeline.io.placer`, whose rules cover gaps, clock glitches and steps,
copies and the fill budget). Every case is counted and reported through
``warn(message, t_ns)``, always with an epoch time.
"""

from __future__ import annotations

from array import array

import numpy as np

from .blocklog import BlockLog

# the placement's names, imported from here by pipeline.io.assemble and the tests
from .placer import FILL_FACTOR, MAX_FILL_SAMPLES, Placement, Placer, Warn  # noqa: F401

#: Sample rates believed (Hz): times are in whole ns, so a period under 1 ns
#: cannot be timed, and below 1 Hz no block is an accelerometer's.
MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 1e9


def _good_blocks(log: BlockLog, warn: Warn) -> tuple[array, float]:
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


def place_blocks(log: BlockLog, warn: Warn) -> tuple[Placement | None, float]:
    """The placement of a channel's usable blocks and its sample rate (Hz).

    None (and NaN) when no block has a usable rate, or there is none; a
    warning says why (at the first block's time, None without a block).
    """
    keep, rate = _good_blocks(log, warn)
    if not keep:
        warn("no block with a usable sample rate: channel left out",
             log.t0_ns[0] if len(log) else None)
        return None, float("nan")
    keep = _in_counter_order(log, keep, warn)
    return Placer(log, keep, rate, warn).run(), rate

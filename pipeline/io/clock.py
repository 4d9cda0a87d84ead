"""The logger's clock, repaired across channels.

The accelerometer blocks carry a counter; the speed samples and pass events
carry only a time. When the counted channels show a lasting step of the
clock (it was set back: the blocks are placed by their counter), the same
step is taken out of the uncounted channels from the same instant, found in
their own file order: the first sample that steps back by about as much, to a
time after the step's landing point. A channel whose clock reads far from
all the others (a timestamp near ``2**63``, the year 2262) while its block
counter runs with theirs is placed by that counter.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from ..recording import iso_time

#: Steps of the counted channels closer than this (ns) are one step of the clock.
SAME_STEP_NS = 1_000_000_000
#: Steps of less than this (ns) are left alone: a sample of the pickup may
#: arrive that late.
MIN_STEP_NS = 100_000_000
#: Steps beyond this (ns, about 146 years) are damage, not a clock set back.
MAX_STEP_NS = 2**62
#: A channel whose data lie this far (ns) from every other's has a clock of its own.
FAR_NS = 60 * 1_000_000_000

Pending = Callable[[str | None, str, int | None], None]  # (channel, message, epoch ns)


def clock_steps(built: Sequence) -> list[tuple[int, int, tuple[str, ...]]]:
    """The clock's steps back as the counted channels saw them, merged.

    Returns ``(clock reading before the step (ns), step (ns), channels)`` in
    time order; one step seen by several channels is given once (the median).
    """
    seen = sorted((before, shift, a.name) for a in built if a is not None
                  for before, shift in a.clock_steps if MIN_STEP_NS <= abs(shift) <= MAX_STEP_NS)
    out: list[list] = []
    for before, shift, name in seen:
        last = out[-1] if out else None
        if (last is not None and abs(before - last[0][-1]) <= SAME_STEP_NS
                and abs(shift - last[1][-1]) <= SAME_STEP_NS):
            last[0].append(before)
            last[1].append(shift)
            last[2].append(name)
        else:
            out.append([[before], [shift], [name]])
    return [(int(np.median(b)), int(np.median(s)), tuple(dict.fromkeys(n))) for b, s, n in out]


def step_index(t_ns: np.ndarray, before_ns: int, shift_ns: int, start: int = 0) -> int | None:
    """First index at or after ``start`` where a series in file order takes the step:
    it goes back by at least half of it, to no earlier than where the step lands."""
    if t_ns.size < 2 or shift_ns >= 0:
        return None
    tol = max(SAME_STEP_NS, abs(shift_ns) // 100)
    # in float: times anywhere in int64 must neither wrap nor overflow the bounds
    t = t_ns.astype(np.float64)
    drop = t[:-1] - t[1:]
    hit = (drop >= abs(shift_ns) / 2) & (t[1:] >= float(before_ns + shift_ns - tol)) & (
        t[:-1] <= float(before_ns + tol))
    hit[:max(0, start - 1)] = False
    found = np.flatnonzero(hit)
    return int(found[0]) + 1 if found.size else None


def correct_uncounted(t_ns: np.ndarray, steps: Sequence[tuple[int, int, tuple[str, ...]]]
                      ) -> tuple[np.ndarray, list[tuple[int, int, int, int, tuple[str, ...]]]]:
    """``t_ns`` (file order) with the counted channels' clock steps taken out.

    Returns the corrected times and, per step applied, ``(index, count,
    clock reading before the step (ns), step (ns), channels that saw it)``. Indices are found on the times as
    read, then the steps are applied from each index on.
    """
    raw = np.asarray(t_ns, dtype=np.int64)
    out = raw.copy()
    applied = []
    start = 0
    for before, shift, names in steps:
        i = step_index(raw, before, shift, start)
        if i is None:
            continue
        applied.append((i, int(out.size - i), before, shift, names))
        start = i + 1
    for i, _, _, shift, _ in applied:
        out[i:] -= shift
    return out, applied


def describe(count: int, what: str, shift_ns: int, names: tuple[str, ...],
             at_ns: int) -> str:
    """The warning for a step applied to an uncounted channel."""
    return (f"the logger's clock stepped back {-shift_ns / 1e9:.3f} s at {iso_time(at_ns, 0.0)} "
            f"(seen by the block counter of {', '.join(names)}): the same correction "
            f"applied to the {count} {what} after it, which carry no counter")


def _block_s(a) -> float:
    return a.nominal / a.rate_hz if a.nominal and a.rate_hz > 0 else float("nan")


def _counter_time(ref, seq: int) -> int:
    """Epoch time (ns) at which ``ref``'s counter puts the block ``seq``."""
    aseq, aidx = ref.anchor
    return ref.origin_ns + round((aidx + (seq - aseq) * ref.nominal) * 1e9 / ref.rate_hz)


def _far(a, others: list) -> bool:
    return all(a.origin_ns > o.end_ns + FAR_NS or a.end_ns < o.origin_ns - FAR_NS
               for o in others)


def place_far_channels(built: dict, pending: Pending) -> None:
    """Re-time a channel whose clock reads far from all the others by the block
    counter it shares with one of them; else name where its clock reads."""
    good = [a for a in built.values() if a is not None]
    if len(good) < 2:
        return
    for name, a in list(built.items()):
        others = [o for o in good if o is not a]
        # the odd one out: far from two or more channels that agree with each other
        if a is None or len(others) < 2 or not _far(a, others) or _far(others[0], others[1:]):
            continue
        ref = next((o for o in others if o.anchor is not None and a.anchor is not None
                    and np.isclose(_block_s(o), _block_s(a), rtol=1e-6)
                    and o.seq_range[0] <= a.anchor[0] <= o.seq_range[1]), None)
        reads = iso_time(a.origin_ns, 0.0)
        near = iso_time(others[0].origin_ns, 0.0)
        if ref is None:
            pending(name, f"the channel's clock reads {reads}, far from the other channels' "
                    f"({near}), and its block counter does not run with theirs: its samples "
                    "lie outside their time", a.origin_ns)
            continue
        origin = _counter_time(ref, a.anchor[0]) - round(a.anchor[1] * 1e9 / a.rate_hz)
        pending(name, f"the channel's clock reads {reads}, far from the other channels' "
                f"({near}); its block counter runs with {ref.name}'s (blocks of the same "
                f"length), so it is placed by that counter (shifted by "
                f"{(origin - a.origin_ns) / 1e9:.6g} s)", origin)
        built[name] = dataclasses.replace(a, origin_ns=origin)
        good = [b for b in built.values() if b is not None]

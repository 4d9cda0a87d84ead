"""The passes of one log in local worker processes.

Once a log is read and its excitation tracked, its passes are independent:
each goes through quality, orders, spectra and the fit on its own
(:func:`pipeline.batch_file.analyze_file`). With ``--workers N`` and a single
input, ``N`` forked processes share them. Fork, because the children then
inherit the recording (copy-on-write): only a pass's index goes out and its
analysis comes back. Results are taken in pass order, so the outputs are those
of a serial run, byte for byte.

A worker that dies (killed, out of memory) does not cost the log: the passes
it had not returned are analysed here, in the parent.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

#: What the forked children run: ``(fn, items)``, set for the pool's lifetime.
_JOB: tuple[Callable, Sequence[tuple]] | None = None


def ignore_sigint() -> None:
    # workers leave Ctrl-C to the parent, which stops the run cleanly
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run(i: int):
    fn, items = _JOB  # type: ignore[misc]
    return fn(*items[i])


def map_passes(fn: Callable, items: Sequence[tuple], workers: int = 1,
               release: bool = False) -> Iterator:
    """``fn(*items[i])`` for every ``i``, yielded in order.

    Parameters
    ----------
    fn : callable
        A module-level function (the children find it by inheritance, not by
        pickling); what it returns must pickle.
    items : sequence of tuple
        Its arguments, one tuple per pass.
    workers : int, optional
        Processes; 1 (or fewer than two items) runs everything here.
    release : bool, optional
        Drop each item from ``items`` (a list, then left holding None) once
        its result is yielded, so that what the item alone holds (a pass's
        tracker readings: 150 MB for a 10-hour log) is freed as the work goes
        rather than at the end. The workers, forked before, keep their copies.

    Yields
    ------
    object
        ``fn(*items[i])``, for ``i = 0, 1, ...``.

    Examples
    --------
    >>> list(map_passes(pow, [(2, 3), (3, 2), (5, 1)], workers=2))
    [8, 9, 5]
    """
    if workers <= 1 or len(items) < 2:
        for i in range(len(items)):
            result = fn(*items[i])
            if release:
                items[i] = None  # type: ignore[index]
            yield result
        return
    global _JOB
    _JOB = (fn, items)
    ex = ProcessPoolExecutor(max_workers=min(int(workers), len(items)),
                             mp_context=multiprocessing.get_context("fork"),
                             initializer=ignore_sigint)
    try:
        futures = [ex.submit(_run, i) for i in range(len(items))]
        for i, fut in enumerate(futures):
            try:
                result = fut.result()
            except BrokenProcessPool:
                # a worker died: the passes not yet returned are done here
                for it in items[i:]:
                    yield fn(*it)
                return
            except Exception:  # noqa: BLE001 - e.g. a result that does not pickle
                result = fn(*items[i])
            if release:
                items[i] = None  # type: ignore[index]
            yield result
    finally:
        _JOB = None
        ex.shutdown(wait=True, cancel_futures=True)

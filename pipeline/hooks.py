"""Timing hooks: what a benchmark or a progress display learns of each stage.

Beside :mod:`pipeline.numeric`, a helper of the runner that the stages and
the outputs may call too; it imports nothing of the package.

The runner (and the writer, for the outputs) opens :func:`stage` around every
stage it runs; a listener added with :func:`listening` hears each stage start
(with the function and the arguments it is called with) and end (with the wall
and CPU seconds it took). Without a listener, :func:`stage` costs a list check.
Stages nest: a listener hears the inner stage's events between the outer's.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass


@dataclass(frozen=True)
class StageEvent:
    """One stage starting (``seconds`` 0) or ending.

    Attributes
    ----------
    name : str
        The stage's name in the chain (``fit``, ``pickup_lag``, ``rerun``, ...).
    phase : str
        ``"start"`` or ``"end"``.
    fn : callable or None
        The stage's function (start only).
    kwargs : dict
        The arguments it is called with (start only).
    wall_s, cpu_s : float
        Wall-clock and this process's CPU seconds the stage took (end only).
    """

    name: str
    phase: str
    fn: Callable | None = None
    kwargs: dict | None = None
    wall_s: float = 0.0
    cpu_s: float = 0.0


_LISTENERS: list[Callable[[StageEvent], None]] = []


@contextlib.contextmanager
def listening(listener: Callable[[StageEvent], None]) -> Iterator[None]:
    """Tell ``listener`` every stage event in this process while the block runs."""
    _LISTENERS.append(listener)
    try:
        yield
    finally:
        _LISTENERS.remove(listener)


@contextlib.contextmanager
def stage(name: str, fn: Callable | None = None, kwargs: dict | None = None) -> Iterator[None]:
    """Run the block as stage ``name`` (its events told to the listeners).

    Examples
    --------
    >>> heard = []
    >>> with listening(lambda e: heard.append((e.name, e.phase))):
    ...     with stage("fit"):
    ...         pass
    >>> heard
    [('fit', 'start'), ('fit', 'end')]
    """
    if not _LISTENERS:
        yield
        return
    for listener in tuple(_LISTENERS):
        listener(StageEvent(name, "start", fn, kwargs))
    t, c = time.perf_counter(), time.process_time()
    try:
        yield
    finally:
        done = StageEvent(name, "end", wall_s=time.perf_counter() - t,
                          cpu_s=time.process_time() - c)
        for listener in tuple(_LISTENERS):
            listener(done)

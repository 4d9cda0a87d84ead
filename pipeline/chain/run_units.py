"""The recordings of a run through the chain: here, in local processes, or on Dask.

:func:`results` yields each recording's :class:`~pipeline.results.file.FileResult`
as it finishes, with its index in the run; the writer takes them in that
order. One recording with workers to spare shares its passes instead
(:mod:`pipeline.pass_pool`). A worker that dies fails its recording only.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

import lazy_loader as lazy

from .. import pass_pool, rotation
from .runner import analyze_file
from .steps_file import failed_file

# Dask (half a second of imports) is needed only for --scheduler; ``distributed``,
# which ``dask.distributed`` re-exports, spares importing ``dask`` to find it
distributed = lazy.load("distributed")


def results(todo, machine, input_file, map_options: dict, workers: int, scheduler):
    """The (index, result) of each input in ``todo`` as it finishes: on the Dask
    cluster, in local processes, or here."""
    if scheduler:
        return run_dask(todo, machine, scheduler, input_file, map_options)
    if workers > 1 and len(todo) > 1:
        return run_local(todo, machine, workers, input_file, map_options)
    # one input: the workers share its passes (pipeline.pass_pool)
    return run_serial(todo, machine, input_file, map_options,
                       pass_workers=workers if len(todo) == 1 else 1)


def _unit_failed(unit: rotation.Unit, reason: str):
    """The result of a unit of work whose worker failed."""
    return dataclasses.replace(failed_file(unit.path, unit.sha256, reason), apart=unit.apart)


def run_serial(tasks, machine, input_file=None, map_options=None, pass_workers: int = 1):
    for i, unit in tasks:
        yield i, analyze_file(unit, machine, input_file=input_file, map_options=map_options,
                              pass_workers=pass_workers)


def run_local(tasks, machine, workers: int, input_file=None, map_options=None):
    """Recordings in ``workers`` local processes; yields (index, result) as they finish."""
    # fork: cheap start, the children need nothing but this module
    ctx = multiprocessing.get_context("fork")
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=pass_pool.ignore_sigint)
    done = False
    try:
        futs = {ex.submit(analyze_file, unit, machine, input_file=input_file,
                          map_options=map_options): (i, unit) for i, unit in tasks}
        for fut in as_completed(futs):
            i, unit = futs.pop(fut)  # the future holds its result: let it go
            try:
                yield i, fut.result()
            except Exception as err:  # noqa: BLE001 - a dead worker fails its input only
                yield i, _unit_failed(unit, f"worker failed: {type(err).__name__}: {err}")
        done = True
    finally:
        if not done:  # interrupted: stop the workers this run started
            for proc in list(getattr(ex, "_processes", {}).values()):
                proc.terminate()
        ex.shutdown(wait=done, cancel_futures=True)


def run_dask(tasks, machine, address: str, input_file=None, map_options=None):
    """Recordings as tasks on the Dask cluster at ``address``; the results come back here."""
    if machine and os.path.exists(machine):  # a file, not the word "paper"
        machine = os.path.abspath(machine)
    if input_file:
        input_file = os.path.abspath(input_file)
    client = distributed.Client(address, timeout="30s")
    try:
        futs = {}
        pending = []
        for i, unit in tasks:
            # workers may run elsewhere: absolute paths (the inputs must be visible there)
            fut = client.submit(analyze_file, unit.absolute(), machine,
                                input_file=input_file, map_options=map_options, pure=False)
            futs[fut.key] = (i, unit)
            pending.append(fut)
        for fut in distributed.as_completed(pending):
            i, unit = futs[fut.key]
            try:
                yield i, dataclasses.replace(fut.result(), path=unit.path)
            except Exception as err:  # noqa: BLE001 - a lost worker fails its input only
                yield i, _unit_failed(unit, f"cluster task failed: {type(err).__name__}: {err}")
            fut.release()
    finally:
        client.close()

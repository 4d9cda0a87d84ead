"""One log's passes in worker processes: the serial run's results, in order,
even when a worker dies."""

from __future__ import annotations

import math
import os

import numpy as np

from pipeline import chain
from pipeline.pass_pool import map_passes

_PARENT = os.getpid()


def _square_or_die(i: int) -> tuple[int, int]:
    # item 3 kills the worker that takes it; the parent then does the rest
    if i == 3 and os.getpid() != _PARENT:
        os._exit(1)
    return i, os.getpid()


def test_results_come_in_order_and_a_dead_worker_loses_no_pass():
    out = list(map_passes(_square_or_die, [(i,) for i in range(8)], workers=2))
    assert [i for i, _ in out] == list(range(8))
    pids = {pid for _, pid in out}
    assert pids - {_PARENT}, "no pass ran in a worker"
    assert dict(out)[3] == _PARENT  # the dead worker's pass, done here


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def test_workers_on_one_log_give_the_serial_results(samples_dir):
    log = samples_dir / "paper_compaction_run.mcap"
    serial = chain.analyze_file(str(log))
    pooled = chain.analyze_file(str(log), pass_workers=2)
    assert len(serial.passes) >= 3 and len(pooled.passes) == len(serial.passes)
    for a, b in zip(serial.passes, pooled.passes, strict=True):
        assert a.result.status == b.result.status
        assert a.result.row.keys() == b.result.row.keys()
        diff = [k for k in a.result.row if not _same(a.result.row[k], b.result.row[k])]
        assert not diff, f"pass {a.window.index}: {diff}"
        if a.result.track is not None:
            np.testing.assert_array_equal(a.result.track.k1_n_per_m, b.result.track.k1_n_per_m)
    assert serial.warnings == pooled.warnings
    # each pass's view made in its worker, as here (the excitation stays there)
    assert [v.pass_no for v in pooled.views] == [p.window.index for p in pooled.passes]
    for a, b in zip(serial.views, pooled.views, strict=True):
        assert a.speed.keys() == b.speed.keys() and a.overlay.keys() == b.overlay.keys()
        for key in a.speed:
            np.testing.assert_array_equal(a.speed[key][1], b.speed[key][1])
    assert serial.diagnostics == pooled.diagnostics


def _echo(i: int) -> int:
    return i


def test_released_items_are_dropped_once_their_result_is_yielded():
    for workers in (1, 2):
        items = [(i,) for i in range(6)]
        for i, r in enumerate(map_passes(_echo, items, workers=workers, release=True)):
            assert r == i
            # this item and those before it let go; those after it still there
            assert items[:i + 1] == [None] * (i + 1)
            assert items[i + 1:] == [(j,) for j in range(i + 1, 6)]
    kept = [(i,) for i in range(3)]
    assert list(map_passes(_echo, kept)) == [0, 1, 2]
    assert kept == [(0,), (1,), (2,)]

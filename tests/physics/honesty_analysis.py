"""The honesty batches' logs read back as a user would (``analyze_file``, the
whole chain from reader to fit) and set against their truth: interval
coverage per pass and point by point along the stiffness track.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from pipeline.chain import analyze_file, single_threaded_blas


def covered(row: dict, truth: dict) -> tuple[bool, float]:
    """Whether the row's 95 % interval covers the pass's stiffness (either
    crossing's or the steady mean), and the log error against the nearest."""
    k, lo, hi = (float(row.get(c, math.nan)) for c in ("k1_n_per_m", "k1_low_n_per_m",
                                                       "k1_high_n_per_m"))
    truths = [v for v in (truth["k1_up"], truth["k1_down"], truth["k1_steady"])
              if np.isfinite(v)]
    if not np.isfinite(k):
        return False, math.nan
    err = min((math.log(k / v) for v in truths), key=abs)
    return any(lo <= v <= hi for v in truths), err


def _rows(path: str) -> list[dict]:
    single_threaded_blas()
    fr = analyze_file(path)
    assert fr.status == "read", fr.reason
    rows = []
    for pa in fr.passes:
        row = dict(pa.result.row)
        tr = pa.result.track
        # the stiffness track rides along for the tests (never written)
        row["_track"] = None if tr is None else (tr.t_s, tr.k1_n_per_m, tr.k1_low_n_per_m,
                                                 tr.k1_high_n_per_m, tr.flag)
        rows.append(row)
    return rows


def track_coverage(row: dict, truth: dict) -> tuple[int, int, float]:
    """Points of the row's track with a value, how many of their 95 % intervals
    cover the soil's truth at the point, and their RMS log error."""
    if row.get("_track") is None:
        return 0, 0, math.nan
    t, k, lo, hi, _ = (np.asarray(v) for v in row["_track"])
    true = np.interp(t, truth["track_t_s"], truth["track_k1"])
    have = np.isfinite(k)
    if not have.any():
        return 0, 0, math.nan
    err = np.log(k[have] / true[have])
    return int(have.sum()), int(np.sum((lo[have] <= true[have]) & (true[have] <= hi[have]))), \
        float(np.sqrt(np.mean(err**2)))


def analyze_logs(paths: list[Path], workers: int = 2) -> list[list[dict]]:
    """Rows of every pass of every log, analyzed by ``analyze_file`` (the whole
    chain, reader to fit) in ``workers`` processes."""
    if workers <= 1:
        return [_rows(str(p)) for p in paths]
    with ProcessPoolExecutor(workers) as ex:
        return list(ex.map(_rows, [str(p) for p in paths]))


def cache_folder(request, name: str) -> Path:
    """pytest's cache folder for the generated logs (kept between runs), or a
    temporary one when the cache plugin is off."""
    cache = getattr(request.config, "cache", None)
    if cache is not None:
        return Path(cache.mkdir(name))
    return request.getfixturevalue("tmp_path_factory").mktemp(name)


def analyzed_files(logs: list[tuple[Path, list[dict]]]) -> dict[str, list]:
    """Per log name, ``(PassResult, truth)`` of each pass of ``logs`` (paths
    with their truth, as :func:`honesty_batch.write_logs` gives them), analyzed
    by ``analyze_file``, the whole chain, in this process."""
    single_threaded_blas()
    out = {}
    for path, truth in logs:
        fr = analyze_file(str(path))
        assert fr.status == "read", fr.reason
        out[path.stem] = [(pa.result, tr) for pa, tr in zip(fr.passes, truth, strict=True)]
    return out

"""The end of a run over the site: its manifest, store, map, lots and pass rows.

:func:`input_parts` is what one finished input leaves in the store;
:func:`finish_site` rebuilds the site's map and statistics from the store at
the end of the run. Loaded by the writer; duckdb, pyproj and shapely load
only for a site with position.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

# through the packages at the call: the merge (duckdb), the lots (shapely) and
# the map's table load only for a site with position (``site.merge``), and the
# outputs' tables once an input is written (``outputs.tables.passes``)
from .. import outputs, site
from . import store
from .modulus import DEFAULT_POISSON, MODULUS_COLUMNS, pass_modulus


def site_row(row: dict, machine: dict | None) -> dict:
    """A pass row with ``machine_id`` after the contract's columns and the modulus
    columns (at the default Poisson ratio; a lot's ratio is applied at the end
    of the run, :func:`rows_in_lots`)."""
    out = {}
    for k, v in row.items():
        out[k] = v
        if k == "message":
            out["machine_id"] = str((machine or {}).get("machine_id") or "")
    out.setdefault("machine_id", str((machine or {}).get("machine_id") or ""))
    out.update(pass_modulus(row, machine, DEFAULT_POISSON))
    return out


def input_parts(out_dir, fr, rows: list[dict]) -> dict:
    """Write one finished input's pass rows and cell passes into the store.

    Returns what its resume record keeps: ``store`` (the files, relative to
    ``DIR/site``) and, for a log with a map, ``map`` (``epsg``, ``cell_m``,
    ``t0_ns``).
    """
    machine_id = (fr.machine or {}).get("machine_id")
    day = store.day_of(fr.t0_ns)
    rel = store.part_path("passes", day, machine_id, fr.sha256)
    table = outputs.tables.passes.arrow_table([{**r, "sha256": fr.sha256} for r in rows])
    store.write_part(out_dir, rel, table)
    out: dict[str, object] = {"store": [rel]}
    if fr.lot_map is not None:
        c1 = {int(r.get("pass", 0)): _num(r.get("c1_ns_per_m")) for r in rows}
        cells = outputs.map.tables.cell_pass_table(fr.lot_map, fr.source, fr.sha256,
                                                   fr.t0_ns, fr.machine, c1)
        rel_c = store.part_path("cell_passes", day, machine_id, fr.sha256)
        store.write_part(out_dir, rel_c, cells)
        out["store"].append(rel_c)
        g = fr.lot_map.grid
        out["map"] = {"epsg": int(g.epsg), "cell_m": float(g.cell_m), "t0_ns": int(fr.t0_ns)}
    return out


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


@dataclass
class SiteOutcome:
    """The site's map (None without position), its ``summary.json`` section,
    the lot of each analysis pass (``(sha256, pass) -> (nu, lot)``) and the
    areas to roll again (``(lot, cell ids, area)``, for ``roll_again.geojson``)."""

    site: object | None
    doc: dict
    pass_lots: dict = field(default_factory=dict)
    roll_again: list = field(default_factory=list)


def _manifest_inputs(records, headers: dict) -> list[dict]:
    """The manifest's inputs: per recording read, its digest, source, path, its
    files (path and sha256 each, in order) and its header (``headers``, by
    digest: :func:`pipeline.continuation.recording_header`, or None)."""
    out = []
    for rec in records:
        e = rec.get("entry", {})
        if e.get("status") == "read" and e.get("sha256"):
            files = [{"path": f.get("path"), "sha256": f.get("sha256")}
                     for f in e.get("files") or () if isinstance(f, dict)]
            out.append({"sha256": e["sha256"], "source": e.get("source"), "path": e.get("path"),
                        "files": files or [{"path": e.get("path"), "sha256": e["sha256"]}],
                        "header": headers.get(e["sha256"])})
    return out


def _with_pending(inputs: list[dict], pending: list[tuple[int, str, str]],
                  places: list[str]) -> list[dict]:
    """The manifest's inputs with the recordings an interrupted run did not get
    to (``pending``: their (place, sha256, path) in the run) in their places
    among this run's (``places``: the run's recordings' sha256 in order), as
    ``pending`` entries: resumed, the site keeps the order of the run that was
    interrupted, whichever of its inputs finished first with several workers."""
    if not pending:
        return inputs
    place = {sha: i for i, sha in enumerate(places)}
    waiting = sorted(pending)
    out = []
    for item in inputs:
        at = place.get(item["sha256"])
        while at is not None and waiting and waiting[0][0] < at:
            _, sha, path = waiting.pop(0)
            out.append({"sha256": sha, "source": os.path.basename(path), "path": path,
                        "pending": True})
        out.append(item)
    out += [{"sha256": sha, "source": os.path.basename(path), "path": path, "pending": True}
            for _, sha, path in waiting]
    return out


def finish_site(out_dir, records, options: dict | None = None) -> SiteOutcome:
    """The site's manifest written, its store pruned to its inputs, and its map
    rebuilt from the store (with ``options``: ``lot``, ``target_k1_n_per_m``,
    ``target_passes``, ``run``, ``headers``: the recordings' headers by digest,
    kept in the manifest)."""
    options = dict(options or {})
    inputs = _manifest_inputs(records, options.get("headers") or {})
    store.prune(out_dir, {i["sha256"] for i in inputs})
    mapped = [r for r in records if r.get("map") and r.get("entry", {}).get("status") == "read"]
    grid = None
    if mapped:
        first = min(mapped, key=lambda r: (r["map"]["t0_ns"], r["entry"]["sha256"]))
        grid = {"epsg": int(first["map"]["epsg"]), "cell_m": float(first["map"]["cell_m"])}
    store.write_manifest(out_dir, _with_pending(inputs, options.get("pending") or [],
                                                options.get("places") or []), grid)
    doc: dict[str, object] = {"store": os.fspath(store.SITE_DIR), "inputs": len(inputs),
                              "grid": grid, **({"run": options["run"]} if "run" in options
                                               else {})}
    if grid is None or not store.has_table(out_dir, "cell_passes"):
        return SiteOutcome(None, doc)
    lots = site.lots.read_lots(options["lot"]) if options.get("lot") else []
    epsg, cell_m = grid["epsg"], grid["cell_m"]
    assign, polys, lot_ids = (site.lots.assigner(lots, epsg, cell_m) if lots
                              else (None, [], []))
    site_map = site.merge.site_map(out_dir, epsg, cell_m, assign)
    curves = site.merge.compaction_curves(site_map, "lot" if lots else "")
    doc["map"] = _site_stats(site_map,
                             site.merge.compaction_curves(site_map, "") if lots else curves,
                             options)
    doc["map"]["crs"] = f"EPSG:{epsg}"
    doc["lots"] = []
    layer: list = []
    for lot, poly, ids in zip(lots, polys, lot_ids, strict=True):
        st = site.lot_stats.lot_statistics(lot, ids, site_map.cells, epsg, cell_m,
                                           curves.get(lot.name, []),
                                           options.get("target_passes"),
                                           options.get("target_k1_n_per_m"))
        st["polygon_area_m2"] = float(poly.area)
        layer += [(lot.name, a.pop("_cells"), a) for a in st["roll_again"]]
        doc["lots"].append(st)
    return SiteOutcome(site_map, doc, site.merge.pass_poisson(site_map) if lots else {}, layer)


def _site_stats(site_map, curves: dict, options: dict) -> dict:
    """Statistics over every mapped cell of the site (no lot file needed)."""
    c = site_map.cells
    count = np.asarray(c["pass_count"], np.int64)
    k1 = np.asarray([np.nan if v is None else v for v in c["k1_last_n_per_m"]], float)
    mod = np.asarray([np.nan if v is None else v for v in c["modulus_last_mn_per_m2"]], float)
    n = int(count.size)
    out = {"cell_m": site_map.cell_m, "cells": n, "area_m2": n * site_map.cell_m ** 2,
           "machines": sorted({m for m in c["machine_id"] if m is not None}),
           "k1": site.lots._spread(k1, "n_per_m"),
           "modulus": site.lots._spread(mod, "mn_per_m2"),
           "pass_count_max": int(count.max(initial=0)),
           "area_pct_by_min_passes": {str(p): 100.0 * float((count >= p).mean())
                                      for p in range(1, int(count.max(initial=0)) + 1)},
           "compaction_curve": curves.get("", [])}
    tp, tk = options.get("target_passes"), options.get("target_k1_n_per_m")
    if tp is not None:
        out["target_passes"] = int(tp)
        out["area_at_target_passes_pct"] = 100.0 * float((count >= tp).mean()) if n else None
    if tk is not None:
        out["target_k1_n_per_m"] = float(tk)
        has = np.isfinite(k1)
        out["area_at_target_k1_pct"] = (100.0 * float((k1[has] >= tk).mean())
                                        if has.any() else None)
    return out


def rows_in_lots(records, pass_lots: dict) -> list[dict]:
    """Every record's pass rows, in order, the modulus at the Poisson ratio of
    the lot holding most of the pass's cells (``lot`` column)."""
    rows = []
    for rec in records:
        sha = rec.get("entry", {}).get("sha256")
        for r in rec["rows"]:
            hit = pass_lots.get((sha, int(r.get("pass", 0) or 0)))
            if hit is None:
                rows.append(r)
                continue
            nu, lot = hit
            old = float(r.get("poisson_ratio", DEFAULT_POISSON))
            scale = (1 - nu * nu) / (1 - old * old)
            r = {**r, **{k: (None if r.get(k) is None else r[k] * scale)
                         for k in MODULUS_COLUMNS}, "poisson_ratio": nu, "lot": lot}
            rows.append(r)
    return rows

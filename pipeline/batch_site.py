"""The site behind ``analyze --out DIR``: which inputs it holds, and what the run tells of them.

With ``--resume`` the site's inputs are those ``DIR`` already holds (its
manifest, ``DIR/site/site.json``), in their order, then the new ones; an
input given twice (the same sha256) counts once. The end of the run gets the
lot file, the targets and the run's record (:func:`site_options`).
"""

from __future__ import annotations

import os
from pathlib import Path

from . import rotation
from .outputs import outdir


def site_inputs(args, out_dir, inputs: list[str], shas: list[str]):
    """The site's inputs: with ``--resume``, those ``DIR`` holds first (in their
    order), then the new ones; an input given twice (the same sha256) once.

    Returns the paths, their sha256 and the (path, why) of those left out.
    """
    old = outdir.site_inputs(out_dir) if getattr(args, "resume", False) else []
    given = {}
    duplicates = []
    for path, sha in zip(inputs, shas, strict=True):
        if sha and sha in given:
            duplicates.append((path, f"the same content as {Path(given[sha]).name} "
                                     "(sha256): counted once"))
        elif sha:
            given[sha] = path
    paths, digests = [], []
    for item in old:  # a file given again keeps its place, under its new path
        sha = str(item.get("sha256") or "")
        if sha and sha not in digests:
            paths.append(given.pop(sha, str(item.get("path") or item.get("source") or sha)))
            digests.append(sha)
    for path, sha in zip(inputs, shas, strict=True):
        if not sha:
            paths.append(path)
            digests.append(sha)
        elif given.get(sha) == path:
            paths.append(given.pop(sha))
            digests.append(sha)
    return paths, digests, duplicates


def site_options(args, map_options: dict, inputs, records, todo, stale, duplicates) -> dict:
    """What the end of the run needs for the site: the lot file, the targets and
    the run's record (what was analysed, resumed, analysed again, left out)."""
    out = {k: map_options[k] for k in ("target_k1_n_per_m", "target_passes")
           if k in map_options}
    if getattr(args, "lot", None):
        out["lot"] = os.path.abspath(args.lot)
    out["run"] = {"resume": bool(getattr(args, "resume", False)),
                  "analysed": [Path(p).name for _, p in todo],
                  "resumed": [Path(inputs[i]).name for i in sorted(records)],
                  "analysed_again": [{"source": Path(p).name, "reason": w} for p, w in stale],
                  "left_out": [{"path": Path(p).name, "reason": w} for p, w in duplicates]}
    return out


def site_units(args, out_dir, units: list[rotation.Unit]):
    """The site's recordings (:func:`site_inputs`): with
    ``--resume`` those ``DIR`` holds first, by their first file and digest,
    then this run's; a recording given twice (the same digest) once. Also the
    (path, why) of those left out."""
    paths, digests, duplicates = site_inputs(
        args, out_dir, [u.path for u in units], [u.sha256 for u in units])
    by_sha = {u.sha256: u for u in units if u.sha256}
    out = []
    for path, sha in zip(paths, digests, strict=True):
        unit = by_sha.get(sha) if sha else None
        if unit is None:  # this run's unreadable file, or one DIR already holds
            unit = next((u for u in units if u.path == path), None) or \
                rotation.Unit((path,), (sha,))
        out.append(unit)
    return out, duplicates

"""The site behind ``analyze --out DIR``: which inputs it holds, and what the run tells of them.

With ``--resume`` the site's inputs are those ``DIR`` already holds (its
manifest, ``DIR/site/site.json``), in their order, then the new ones; an
input given twice (the same sha256) counts once; a stored recording is read
again from its files at their stored paths (the manifest's ``files``). A new
file that continues a stored recording is joined to it
(:mod:`pipeline.continuation`). The end of the run gets the lot file, the
targets and the run's record (:func:`site_options`).
"""

from __future__ import annotations

import os
from pathlib import Path

from . import continuation, rotation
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
        if item.get("pending") and sha not in given:
            continue  # an interrupted run's place for an input not given again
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


def site_options(args, map_options: dict, inputs, records, todo, stale, duplicates,
                 joined: continuation.Continued | None = None) -> dict:
    """What the end of the run needs for the site: the lot file, the targets,
    the recordings' headers (for the manifest) and the run's record (what was
    analysed, resumed, analysed again, joined to a stored recording, left out)."""
    out = {k: map_options[k] for k in ("target_k1_n_per_m", "target_passes")
           if k in map_options}
    if getattr(args, "lot", None):
        out["lot"] = os.path.abspath(args.lot)
    out["headers"] = dict(joined.headers) if joined is not None else {}
    out["run"] = {"resume": bool(getattr(args, "resume", False)),
                  "analysed": [Path(p).name for _, p in todo],
                  "resumed": [Path(inputs[i]).name for i in sorted(records)],
                  "analysed_again": [{"source": Path(p).name, "reason": w} for p, w in stale],
                  "continued": list(joined.continued) if joined is not None else [],
                  "not_continued": list(joined.not_continued) if joined is not None else [],
                  "left_out": [{"path": Path(p).name, "reason": w} for p, w in duplicates]}
    return out


def _stored_unit(item: dict, path: str) -> rotation.Unit:
    """A stored recording as the manifest names it: its files (path and sha256
    each) in order, the first under ``path`` (where this run found it, when
    given again); a manifest without ``files`` names the first file only."""
    files = [f for f in item.get("files") or () if isinstance(f, dict)]
    sha = str(item.get("sha256") or "")
    if len(files) < 2:
        return rotation.Unit((path,), (sha,))
    paths = [str(f.get("path") or "") for f in files]
    return rotation.Unit((path, *paths[1:]), tuple(str(f.get("sha256") or "") for f in files))


def site_units(args, out_dir, units: list[rotation.Unit], machine_file=None):
    """The site's recordings (:func:`site_inputs`): with ``--resume`` those
    ``DIR`` holds first, by their files and digest, then this run's; a
    recording given twice (the same digest) once; a new one that continues a
    stored one joined to it (:func:`pipeline.continuation.join_stored`).

    Returns
    -------
    units : list of Unit
    duplicates : list of (str, str)
        The (path, why) of those left out.
    joined : Continued
        What the joining did, and every recording's header.
    """
    paths, digests, duplicates = site_inputs(
        args, out_dir, [u.path for u in units], [u.sha256 for u in units])
    by_sha = {u.sha256: u for u in units if u.sha256}
    stored = {str(i.get("sha256")): i for i in outdir.site_inputs(out_dir)
              if i.get("sha256") and not i.get("pending")} if getattr(args, "resume", False) else {}
    out = []
    for path, sha in zip(paths, digests, strict=True):
        unit = by_sha.get(sha) if sha else None
        if unit is None and sha in stored:  # one DIR already holds
            unit = _stored_unit(stored[sha], path)
        if unit is None:  # this run's unreadable file
            unit = next((u for u in units if u.path == path), None) or \
                rotation.Unit((path,), (sha,))
        out.append(unit)
    known = {sha: i.get("header") for sha, i in stored.items() if "header" in i}
    joined = continuation.join_stored(out, set(stored), machine_file, known)
    return joined.units, duplicates, joined


def keep_replaced(out_dir, records: dict[int, dict], replaced: dict[int, str],
                  options: dict) -> None:
    """A stored recording kept in the site in place of the joined one that
    replaces it when the joined one was not finished (an interrupted run):
    its record and store files are still there, and ``--resume`` joins it again."""
    for i, sha in replaced.items():
        if i in records:
            continue
        rec, _ = outdir.resume_state(out_dir, sha, options)
        if rec is not None:
            records[i] = rec

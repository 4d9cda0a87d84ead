"""A new file that continues a recording the site already holds (``--resume``).

A logger rotates its files while it records; the files of one recording may
reach the site in two runs (the evening's copy takes the files the logger
has closed, the next morning's the last one). With ``--resume``, a new
recording whose header (:mod:`pipeline.io.mcap.probe`: the machine, the span of
its log times) continues a stored one, or is continued by it, within the
rotation's gap (:data:`pipeline.rotation.JOIN_GAP_S`), is joined with the
stored recording's files, read again at their stored paths: the joined
recording is analysed as one (a pass cut by the rotation is one pass) and
takes the stored recording's place in the site, whose rows it replaces. When a
stored file cannot be read at its stored path, or is not the file it was
(another sha256), the new recording is analysed alone, and the reason is
named (``summary.json`` ``site.run.not_continued``).

The site's manifest keeps what this needs of each recording: its files
(path and sha256 each, in the recording's order) and its header
(:func:`recording_header`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from . import discovery, rotation
from .io.atomic import file_sha256
from .io.mcap.probe import Header, probe


def recording_header(paths, machine_file=None) -> dict | None:
    """What the site's manifest keeps of a recording's header: ``first_ns``
    (its first file's first log time), ``last_ns`` (its last file's last),
    ``machine`` (the parameters it is analysed with, as decimal strings) and
    ``machine_id``; None when a file has no header to go by (CSV, unreadable)."""
    first = probe(paths[0], machine_file)
    last = first if len(paths) == 1 else probe(paths[-1], machine_file)
    if first is None or last is None:
        return None
    return {"first_ns": int(first.first_ns), "last_ns": int(last.last_ns),
            "machine": dict(first.machine), "machine_id": first.machine_id}


def _as_header(doc: dict, path: str) -> Header:
    """A recording's stored header as the probe's (for
    :func:`pipeline.rotation.why_apart`), named by ``path``."""
    return Header(path, int(doc["first_ns"]), int(doc["last_ns"]), dict(doc["machine"]),
                  str(doc.get("machine_id", "")))


def _joins(stored: dict, stored_paths, new: dict, new_paths) -> bool:
    """Whether the new recording continues the stored one, or the stored one it
    (the same machine, the gap of a rotation)."""
    old_h, new_h = _as_header(stored, stored_paths[-1]), _as_header(new, new_paths[-1])
    return (rotation.why_apart(old_h, new_h, "", "") is None
            or rotation.why_apart(new_h, old_h, "", "") is None)


def unreadable(unit: rotation.Unit) -> str | None:
    """Why a stored recording's files cannot be joined (the first file that is
    not at its stored path, or not the file it was), or None."""
    for path, sha in zip(unit.paths, unit.sha256s, strict=True):
        why = discovery.not_regular(path) if os.path.lexists(path) else "it is not there"
        if why is None:
            try:
                why = None if file_sha256(path) == sha else \
                    "its content changed since it was analysed (another sha256)"
            except OSError as err:
                why = f"it cannot be read ({err.strerror or err})"
        if why is not None:
            return f"{Path(path).name} at its stored path {path}: {why}"
    return None


@dataclass
class Continued:
    """The site's recordings once the new ones that continue stored ones are
    joined to them, and what the run's record tells of it.

    Attributes
    ----------
    units : list of Unit
        The site's recordings, in order; a joined one in its stored one's place.
    headers : dict
        Per recording digest, its header (:func:`recording_header`) or None.
    replaced : dict
        Per joined recording's index in ``units``, the digest of the stored
        recording it replaces (kept when the joined one is not finished).
    continued, not_continued : list of dict
        ``source`` (the new recording), ``recording`` (the stored one it
        continues), and ``files`` (the joined recording's) or ``reason``.
    """

    units: list
    headers: dict
    replaced: dict
    continued: list
    not_continued: list

    @property
    def warnings(self) -> list[tuple[str, str]]:
        """``(source, why)`` of each new recording analysed alone."""
        return [(n["source"], n["reason"]) for n in self.not_continued]


def join_stored(units: list[rotation.Unit], stored: set[str], machine_file=None,
                known: dict | None = None) -> Continued:
    """The site's recordings with each new one joined to the stored one it continues.

    Parameters
    ----------
    units : list of Unit
        The site's recordings (:func:`pipeline.batch_site.site_units`): the
        stored ones (their files at their stored paths), then this run's.
    stored : set of str
        The digests of the recordings the site held before this run.
    machine_file : path-like, optional
        ``--machine``.
    known : dict, optional
        The stored recordings' headers by digest (the manifest's).

    Returns
    -------
    Continued
    """
    heads = dict(known or {})
    for u in units:
        if u.sha256 not in heads:
            heads[u.sha256] = recording_header(u.paths, machine_file)
    out = Continued(list(units), heads, {}, [], [])
    for new in [u for u in units if u.sha256 not in stored]:
        h_new = heads.get(new.sha256)
        if h_new is None:
            continue
        for k, old in enumerate(out.units):
            if old.sha256 not in stored and k not in out.replaced:
                continue
            if set(old.sha256s) <= set(new.sha256s):  # given again, with the files after it
                _replace(out, k, old, new, new, [Path(p).name for p in new.paths])
                break
            h_old = heads.get(old.sha256)
            if h_old is not None and _joins(h_old, old.paths, h_new, new.paths):
                _join(out, k, old, new, machine_file)
                break
    return out


def _replace(out: Continued, k: int, old: rotation.Unit, new: rotation.Unit,
             unit: rotation.Unit, files: list[str]) -> None:
    """``unit`` in the place of the stored ``old``, the new recording ``new`` gone."""
    out.units[k] = unit
    out.units.remove(new)
    out.replaced.setdefault(k, old.sha256)
    out.continued.append({"source": Path(new.path).name, "recording": Path(old.path).name,
                          "files": files})


def _join(out: Continued, k: int, old: rotation.Unit, new: rotation.Unit, machine_file) -> None:
    """Join ``new`` to the stored ``old`` (at ``k``) when its files can be read."""
    names = {"source": Path(new.path).name, "recording": Path(old.path).name}
    why = unreadable(old)
    if why is None:
        joined = rotation.group_inputs([*old.paths, *new.paths], [*old.sha256s, *new.sha256s],
                                       machine_file)
        if len(joined) != 1:
            why = "; ".join(a for u in joined for a in u.apart) or "they do not join"
    if why is not None:
        out.not_continued.append({**names, "reason": f"{why}: analysed alone"})
        return
    unit = joined[0]
    out.headers[unit.sha256] = recording_header(unit.paths, machine_file)
    _replace(out, k, old, new, unit, [Path(p).name for p in unit.paths])

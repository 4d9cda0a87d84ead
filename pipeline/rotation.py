"""Which input files are one recording: a logger's rotated files joined (contract v3 section 1).

Loggers rotate their files by size or time (``ros2 bag record
--max-bag-duration``). Consecutive MCAP files of one machine (the same
``machine_id`` and machine parameters), the next one's first message within
``JOIN_GAP_S`` of the last one's, are one recording; so are the files of a
ROS 2 bag folder (``metadata.yaml`` beside ``*_0.mcap``, ``*_1.mcap``, ...),
in the bag's order (its ``relative_file_paths``, else the files' index).
The grouping reads only the files' headers (:mod:`pipeline.io.mcap.probe`); the
recording is then read file by file and joined before its passes are found
(:func:`pipeline.io.join.join_recordings`).

Files that do not join a neighbour stay recordings of their own, and the
reason is named (:attr:`Unit.apart`): a gap beyond ``JOIN_GAP_S``, an
overlap, the same bytes twice, or another machine. CSV exports carry no
absolute time (contract section 2) and are never joined.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from .io.mcap.probe import Header, probe

#: Largest gap between one file's last message and the next file's first
#: that is still a rotation of one recording (s, contract v3 section 1).
JOIN_GAP_S = 5.0
#: Overlap accepted between consecutive files (s): a logger may write the
#: block in hand at the rotation into both files (the join keeps it once).
OVERLAP_S = 1.0
#: The file beside the ``.mcap`` files of a ROS 2 bag folder.
BAG_METADATA = "metadata.yaml"
_INDEX = re.compile(r"_(\d+)$")


@dataclass(frozen=True)
class Unit:
    """One recording's input files, in time order: the unit of parallel work.

    Attributes
    ----------
    paths : tuple of str
        The files, the recording's first file first (its name is the
        recording's ``source``).
    sha256s : tuple of str
        Each file's digest ("" when it cannot be read).
    apart : tuple of str
        Why a neighbouring file did not join this recording, in words,
        each naming that file.
    """

    paths: tuple[str, ...]
    sha256s: tuple[str, ...]
    apart: tuple[str, ...] = ()

    @property
    def path(self) -> str:
        return self.paths[0]

    @property
    def sha256(self) -> str:
        """The recording's digest: its file's, or for a recording across files
        the sha256 of their digests in order (so a file added to the
        recording makes it another recording for ``--resume``)."""
        if len(self.sha256s) == 1:
            return self.sha256s[0]
        return hashlib.sha256("\n".join(self.sha256s).encode()).hexdigest()

    def absolute(self) -> Unit:
        """The same unit with absolute paths (for workers elsewhere)."""
        return replace(self, paths=tuple(os.path.abspath(p) for p in self.paths))


def bag_order(folder: Path) -> list[str]:
    """The file names of a ROS 2 bag in the bag's order: its ``metadata.yaml``'s
    ``relative_file_paths`` list (read as plain text: ``- name`` lines under
    that key), or empty when it has none."""
    try:
        lines = (folder / BAG_METADATA).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    names, inside, indent = [], False, 0
    for line in lines:
        text = line.strip()
        if text.startswith("relative_file_paths:"):
            inside, indent = True, len(line) - len(line.lstrip())
            continue
        if inside:
            if text.startswith("- "):
                names.append(Path(text[2:].strip().strip("'\"")).name)
            elif text and len(line) - len(line.lstrip()) <= indent:
                break
    return names


def _bag_key(path: str, orders: dict[Path, list[str]]) -> tuple[int, int, str]:
    """Sort key of a file in its bag: its place in the metadata's list, else
    the index ending its stem (``bag_2.mcap`` -> 2), else its name."""
    p = Path(path)
    names = orders[p.parent]
    if p.name in names:
        return 0, names.index(p.name), p.name
    m = _INDEX.search(p.stem)
    return 1, int(m.group(1)) if m else 1 << 62, p.name


def _machine_difference(a: Header, b: Header) -> str:
    """The first machine parameter that differs between two files, in words."""
    keys = ["machine_id", *sorted(set(a.machine) | set(b.machine) - {"machine_id"})]
    for k in keys:
        if a.machine.get(k) != b.machine.get(k):
            return f"{k} {a.machine.get(k, '(none)')} against {b.machine.get(k, '(none)')}"
    return "none"  # pragma: no cover - called only when they differ


def why_apart(prev: Header, nxt: Header, prev_sha: str, next_sha: str) -> str | None:
    """Why ``nxt`` does not continue ``prev``'s recording, or None when it does."""
    name = Path(prev.path).name
    if prev_sha and prev_sha == next_sha:
        return f"the same bytes as {name} (same sha256): not a continuation"
    if prev.machine != nxt.machine:
        return f"the machine differs from {name}'s ({_machine_difference(prev, nxt)})"
    gap_s = (nxt.first_ns - prev.last_ns) / 1e9
    if gap_s > JOIN_GAP_S:
        return (f"its first message is {gap_s:.1f} s after the last of {name}, beyond the "
                f"{JOIN_GAP_S:g} s of a rotation: a recording of its own")
    if gap_s < -OVERLAP_S:
        return (f"it overlaps {name} by {-gap_s:.1f} s (more than the {OVERLAP_S:g} s of a "
                "block written into both files): not a continuation")
    return None


def _chains(order: list[int], headers: dict[int, Header], shas: Sequence[str],
            apart: dict[int, list[str]]) -> list[list[int]]:
    """Consecutive files joined into chains, the reasons of each break noted on
    the file after it."""
    chains: list[list[int]] = []
    for i in order:
        why = None if not chains else why_apart(headers[chains[-1][-1]], headers[i],
                                                 shas[chains[-1][-1]], shas[i])
        if chains and why is None:
            chains[-1].append(i)
        else:
            if why is not None:
                apart.setdefault(i, []).append(why)
            chains.append([i])
    return chains


def _near_other_machine(i: int, headers: dict[int, Header]) -> str | None:
    """Why a file that starts a recording does not continue the file of another
    machine that ends within ``JOIN_GAP_S`` before it (None when none does)."""
    h = headers[i]
    for j, o in headers.items():
        gap_s = (h.first_ns - o.last_ns) / 1e9
        if j != i and o.machine != h.machine and -OVERLAP_S <= gap_s <= JOIN_GAP_S:
            return (f"it follows {Path(o.path).name} within {max(gap_s, 0.0):.2f} s, but the "
                    f"machine differs ({_machine_difference(o, h)}): a recording of its own")
    return None


def group_inputs(paths: Sequence[str], sha256s: Sequence[str],
                 machine_file: str | os.PathLike | None = None) -> list[Unit]:
    """The input files grouped into recordings.

    Parameters
    ----------
    paths : sequence of str
        The input files, in the run's order.
    sha256s : sequence of str
        Their digests ("" for a file that cannot be read).
    machine_file : path-like, optional
        ``--machine FILE``: then every file has that machine.

    Returns
    -------
    list of Unit
        In the order of each recording's earliest input; a file whose header
        cannot be read (CSV, not MCAP, no machine) is a unit of its own.
    """
    headers = {i: h for i, p in enumerate(paths)
               if (h := probe(p, machine_file)) is not None}
    bags: dict[Path, list[int]] = {}
    loose: dict[str, list[int]] = {}
    for i in headers:
        folder = Path(paths[i]).parent
        if (folder / BAG_METADATA).is_file():
            bags.setdefault(folder, []).append(i)
        else:
            loose.setdefault(json.dumps(headers[i].machine, sort_keys=True), []).append(i)
    apart: dict[int, list[str]] = {}
    chains: list[list[int]] = []
    orders = {folder: bag_order(folder) for folder in bags}
    for members in bags.values():
        order = sorted(members, key=lambda i: _bag_key(paths[i], orders))
        chains += _chains(order, headers, sha256s, apart)
    loose_chains = []
    for members in loose.values():
        order = sorted(members, key=lambda i: (headers[i].first_ns, paths[i]))
        loose_chains += _chains(order, headers, sha256s, apart)
    for chain in loose_chains:
        why = _near_other_machine(chain[0], headers)
        if why is not None:
            apart.setdefault(chain[0], []).append(why)
    chains += loose_chains
    chains += [[i] for i in range(len(paths)) if i not in headers]
    chains.sort(key=min)
    return [Unit(tuple(paths[i] for i in c), tuple(sha256s[i] for i in c),
                 tuple(f"{Path(paths[i]).name}: {w}" for i in c for w in apart.get(i, ())))
            for c in chains]

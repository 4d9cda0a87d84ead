"""A file's warnings as a person reads them: one line per cause, with the
passes it covers and how often.

The analysis tells a warning per pass and event (``small_lot.mcap: pass 4:
k1 along the pass varies from ...``); a lot of nine passes on varying soil
then reads as nine near-identical lines. Here the warnings of one file that
differ only in their numbers and their pass are one line, naming the passes
(``passes 1-4, 6``) and the range of each number that differs. These lines
are what the terminal, the report, ``summary.json`` and the recording show
and count, so each says the same number. Stiffnesses in N/m are shown in
MN/m. Standard library only, like :mod:`.units`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field

from .units import without_source

#: A warning's pass prefix: ``pass 3: `` or ``pass 3 (t=1.5..14.5 s, ...): ``.
_PASS = re.compile(r"^pass (\d+)(?: \([^)]*\))?: ")
#: A number in a warning's text (signs, decimals, exponents), or an ISO time.
_NUMBER = re.compile(r"\d{4}-\d\d-\d\dT[\d:.]+Z|[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
#: A stiffness in N/m, or a range of them (``8.3e+06 to 1.2e+07 N/m``), to be shown in MN/m.
_N_PER_M = re.compile(r"(?:([-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?) to )?"
                      r"([-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?) N/m\b(?!/)")
#: Wordings of one cause that differ beyond their numbers (joined when grouped).
_SAME_CAUSE = ((re.compile(r"just (?:before the run-down|after the run-up)"),
                "at an end of the sweep"),)
#: A soft zone (:mod:`pipeline.fit.track_zones`): from, to, its k1 and depth.
_ZONE = re.compile(r"^soft zone from t=(\S+) to (\S+) s .*?k1 down to (\S+) MN/m, (\S+) % ")
#: A track disagreeing with its pass (:mod:`pipeline.fit.track_zones`).
_DISAGREE = re.compile(r"^the stiffness track \(median (\S+) MN/m.*?the pass's k1 \((\S+) MN/m")
#: The warning of a track that varies along the lane (:mod:`pipeline.fit.track_pass`).
_VARIES = re.compile(r"^k1 along the pass varies from (\S+) to (\S+) MN/m, (\S+) x ")


@dataclass
class _Group:
    """The warnings of one cause: their pass numbers and texts, in order."""

    template: str
    passes: list[int] = field(default_factory=list)
    texts: list[str] = field(default_factory=list)
    #: the texts in the cause's common wording (:data:`_SAME_CAUSE`)
    common: list[str] = field(default_factory=list)


def in_mn_per_m(text: str) -> str:
    """``text`` with each ``<number> N/m`` and ``<number> to <number> N/m``
    written in MN/m (3 significant digits)."""
    def sub(m: re.Match) -> str:
        head = f"{float(m.group(1)) / 1e6:.3g} to " if m.group(1) else ""
        return f"{head}{float(m.group(2)) / 1e6:.3g} MN/m"
    return _N_PER_M.sub(sub, text)


def pass_ranges(numbers: Sequence[int]) -> str:
    """``1-4, 6, 8-9`` for the pass numbers (sorted, each once)."""
    out: list[str] = []
    run: list[int] = []
    for n in sorted(set(numbers)):
        if run and n == run[-1] + 1:
            run.append(n)
            continue
        if run:
            out.append(f"{run[0]}" if len(run) == 1 else f"{run[0]}–{run[-1]}")
        run = [n]
    if run:
        out.append(f"{run[0]}" if len(run) == 1 else f"{run[0]}–{run[-1]}")
    return ", ".join(out)


def _groups(warnings: Sequence[str], source: str) -> list[_Group]:
    groups: dict[tuple[bool, str], _Group] = {}
    for w in warnings:
        line = without_source(str(w), source).strip()
        if not line:
            continue
        m = _PASS.match(line)
        text = line[m.end():] if m else line
        common = text
        for pattern, words in _SAME_CAUSE:
            common = pattern.sub(words, common)
        key = (m is not None, _NUMBER.sub("#", common))
        g = groups.setdefault(key, _Group(key[1]))
        if m:
            g.passes.append(int(m.group(1)))
        g.texts.append(text)
        g.common.append(common)
    return list(groups.values())


def _ranged(texts: Sequence[str]) -> str:
    """The texts' common wording with each number that differs as its range."""
    slots = [_NUMBER.findall(t) for t in texts]
    pieces = _NUMBER.split(texts[0])
    out = [pieces[0]]
    for i, piece in enumerate(pieces[1:]):
        vals = [s[i] for s in slots if i < len(s)]
        out.append(vals[0] if len(set(vals)) == 1 else _span(vals))
        out.append(piece)
    return "".join(out)


def _span(vals: Sequence[str]) -> str:
    try:
        nums = [float(v) for v in vals]
    except ValueError:  # times: the first and the last
        return f"{vals[0]} to {vals[-1]}"
    lo, hi = min(nums), max(nums)
    big = max(abs(lo), abs(hi)) >= 1e4
    return f"{lo:.3g} to {hi:.3g}" if big else f"{lo:g} to {hi:g}"


def _varies_line(g: _Group) -> str:
    """The lane-variation warning of several passes, in one line."""
    parts = []
    for n, t in zip(g.passes, g.texts, strict=True):
        m = _VARIES.match(t)
        if m:
            parts.append(f"{n}: {m.group(1)}–{m.group(2)}")
    return ("k1 varies along the lane beyond its track's short-lag noise: the "
            "soil is not uniform under the drum (range per pass, MN/m: " + "; ".join(parts)
            + "; see each pass's stiffness track)")


def _zones_line(g: _Group) -> str:
    """The soft zones of several passes, in one line: where and how deep each is."""
    parts = []
    for n, t in zip(g.passes, g.texts, strict=True):
        m = _ZONE.match(t)
        if m:
            parts.append(f"pass {n} t={m.group(1)}–{m.group(2)} s down to {m.group(3)} MN/m "
                         f"({m.group(4)} %)")
    return ("soft zones, k1 below the pass's own level beyond both intervals: "
            + ", ".join(parts) + " (see each pass's stiffness track)")


def _line(g: _Group) -> str:
    if not g.passes:
        head = g.texts[0] if len(g.texts) == 1 else (
            f"{_ranged(g.common)} ({len(g.texts)} times)")
        return in_mn_per_m(head)
    n = len(set(g.passes))
    head = f"pass {g.passes[0]}" if n == 1 else f"{n} passes ({pass_ranges(g.passes)})"
    if len(g.texts) == 1:
        body = in_mn_per_m(g.texts[0])
    elif all(_VARIES.match(t) for t in g.texts):
        body = _varies_line(g)
    elif all(_ZONE.match(t) for t in g.texts):
        body = _zones_line(g)
    elif all(_DISAGREE.match(t) for t in g.texts):
        body = ("the stiffness track's median and the pass's k1 disagree beyond their "
                "intervals (track against pass, MN/m: " + "; ".join(
                    f"pass {n}: {m.group(1)} against {m.group(2)}" for n, t in
                    zip(g.passes, g.texts, strict=True) if (m := _DISAGREE.match(t)))
                + "): one of them misreads the pass; the soft zones tell where")
    else:
        body = in_mn_per_m(_ranged(g.common))
    return f"{head}: {body}"


def warning_lines(warnings: Sequence[str], source: str) -> list[str]:
    """The file's warnings, one line per cause, each ``SOURCE: ...``.

    Parameters
    ----------
    warnings : sequence of str
        The file's warnings as the analysis told them (``FileResult.warnings``),
        first lines only are read (no tracebacks).
    source : str
        The input's file name, the prefix of each line.

    Returns
    -------
    list of str
        ``SOURCE: pass 3: ...`` for a cause of one pass, ``SOURCE: 9 passes
        (1-9): ...`` for one of several, ``SOURCE: ...`` for one of the file.
    """
    return [f"{source}: {_line(g)}" for g in _groups(warnings, source)]


def first_pass(line: str, source: str) -> int | None:
    """The first pass a line of :func:`warning_lines` covers, or None."""
    text = without_source(line, source)
    m = re.match(r"^(?:pass (\d+)|\d+ passes \((\d+))", text)
    return int(m.group(1) or m.group(2)) if m else None

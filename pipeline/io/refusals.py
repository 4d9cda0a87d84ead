"""The words of a refusal: what was found, what was expected, and the closest match.

A log the readers cannot map is refused with everything a user needs to write
the mapping: for an MCAP file its topics with their schema names and
encodings, for a CSV its header and the delimiter guessed, and where one
exists the found name that looks like each missing channel
(``did you mean /imu/drum -> drum_accel?``).
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Mapping

#: Words that point at a contract channel inside another logger's names.
CHANNEL_WORDS = {
    "drum_accel": ("drum", "bandage", "trommel", "walze"),
    "frame_front_accel": ("front", "vorn", "vorne"),
    "frame_rear_accel": ("rear", "hinten", "back"),
    "vibrator_rpm": ("rpm", "speed", "drehzahl", "vibrator", "freq"),
    "time": ("time", "zeit", "timestamp", "datum"),
}
HELP = "map it with an [input] table or --input FILE: docs/input_mapping.md"


def _words(name: str) -> list[str]:
    return [w for w in re.split(r"[^a-z0-9]+", name.lower()) if w]


def suggestions(found: Iterable[str], wanted: Mapping[str, str]) -> list[tuple[str, str]]:
    """``(found name, channel)`` pairs: for each wanted channel (name -> its contract
    topic or column) the found name that most looks like it, each name used once."""
    found = list(found)
    out: list[tuple[str, str]] = []
    used: set[str] = set()
    for channel, contract in wanted.items():
        words = CHANNEL_WORDS.get(channel, ())
        hits = [f for f in found if f not in used and f != contract
                and any(w.startswith(k) for w in _words(f) for k in words)]
        if not hits:
            hits = difflib.get_close_matches(contract, [f for f in found if f not in used],
                                             n=1, cutoff=0.6)
        if hits:
            used.add(hits[0])
            out.append((hits[0], channel))
    return out


def did_you_mean(pairs: list[tuple[str, str]]) -> str:
    if not pairs:
        return ""
    return "; did you mean " + ", ".join(f"{f} -> {c}" for f, c in pairs) + "?"


def mcap_refusal(expected: Iterable[str], topics: Mapping[str, tuple[str, str]],
                 unusable: Mapping[str, str], lost: str, wanted: Mapping[str, str]) -> str:
    """Why an MCAP file holds no data the readers can use.

    Parameters
    ----------
    expected : iterable of str
        The topics looked for.
    topics : mapping
        Every topic in the file -> (schema name, message encoding).
    unusable : mapping
        Topics found but not decodable -> why.
    lost : str
        Damage found by the scan, in words ("" if none).
    wanted : mapping
        Channel -> contract topic, for the closest-match hint.
    """
    msg = "no contract data (" + ", ".join(expected) + ") in the file"
    if unusable:
        msg += ": " + "; ".join(f"{t}: {why}" for t, why in unusable.items())
    if topics:
        msg += "; found " + ", ".join(f"{t} ({s or 'no schema'}, {e})"
                                      for t, (s, e) in topics.items())
    else:
        msg += "; found no channel at all"
    if lost:
        msg += f"; {lost}"
    pairs = suggestions([t for t in topics if t not in wanted.values()], wanted)
    if pairs:
        msg += did_you_mean(pairs) + f" ({HELP})"
    return msg


def csv_refusal(what: str, header: list[str], delimiter: str, sniffed: bool,
                wanted: Mapping[str, str]) -> str:
    """Why a CSV file cannot be read: the header, the delimiter guessed, the closest match."""
    how = "guessed" if sniffed else "given"
    msg = (f"{what} (header: {delimiter.join(header)}; delimiter {delimiter!r} {how})")
    pairs = suggestions([h for h in header if h not in wanted.values()], wanted)
    if pairs:
        msg += did_you_mean([(repr(f), c) for f, c in pairs]) + f" ({HELP})"
    return msg

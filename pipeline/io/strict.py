"""Strict reading of tables: an unknown key is an error naming the closest known one.

Machine files and input mappings are typed by hand; a misspelt key that is
silently ignored gives a default in its place (``c2_Ns_per_m`` quietly gives
``c2 = 0``), so every reader of such a table refuses keys it does not know.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def closest(word: str, known: Iterable[str]) -> str | None:
    """The known word nearest to ``word`` (case ignored), or None when none is close."""
    known = list(known)
    by_lower = {k.lower(): k for k in known}
    hit = difflib.get_close_matches(word.lower(), list(by_lower), n=1, cutoff=0.6)
    return by_lower[hit[0]] if hit else None


def did_you_mean(word: str, known: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest known word, else ``""``."""
    hit = closest(word, known)
    return f"; did you mean {hit!r}?" if hit else ""


def unknown_keys(table: Iterable[str], known: Iterable[str], where: str) -> list[str]:
    """One message per key of ``table`` not in ``known``, each naming the closest.

    Parameters
    ----------
    table : iterable of str
        The keys found.
    known : iterable of str
        The keys allowed.
    where : str
        The table, in words (``[machine]``), for the message.
    """
    known = list(known)
    allowed = set(known)
    return [f"unknown key {key!r} in {where}{did_you_mean(key, known)}"
            for key in table if key not in allowed]

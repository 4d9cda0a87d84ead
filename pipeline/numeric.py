"""numpy's and scipy's RuntimeWarnings, caught and told in the pipeline's words.

A raw ``RuntimeWarning: invalid value encountered in multiply`` on stderr,
with a library's source line, means nothing to a user. The reader masks the
values that caused them (NaN, absurd values), so in a stage they reveal a
condition the masking missed: each distinct one becomes one pipeline warning
naming the file, the stage, the pass and its time, in words; where in the code
it arose goes to the debug log only.
"""

from __future__ import annotations

import contextlib
import logging
import warnings
from collections.abc import Callable, Iterator

_log = logging.getLogger(__name__)


def _where(filename: str, lineno: int) -> str:
    """``pipeline/tracking/demod.py:132`` or ``scipy/integrate/_quadrature.py:336``:
    the path from the package folder on, never the machine's own folders."""
    parts = filename.replace("\\", "/").split("/")
    for i in range(len(parts) - 1, -1, -1):
        if parts[i] in ("pipeline", "numpy", "scipy", "filterpy", "pandas"):
            return "/".join(parts[i:]) + f":{lineno}"
    return f"{parts[-1]}:{lineno}"


@contextlib.contextmanager
def numeric_warnings(note: Callable[[str], None], what: str) -> Iterator[None]:
    """Catch the RuntimeWarnings of the block; ``note(text)`` each distinct one.

    ``what`` names the file, stage and time (``run7.mcap: pass 2 (t=10.0 s):
    order tracking``). Other warnings are passed on unchanged.
    """
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", RuntimeWarning)
            yield
    finally:  # told even when the stage then fails
        _tell(caught, note, what)


def _tell(caught: list, note: Callable[[str], None], what: str) -> None:
    seen: dict[tuple[str, str], int] = {}
    for w in caught:
        if issubclass(w.category, RuntimeWarning):
            key = (str(w.message), _where(w.filename, w.lineno))
            seen[key] = seen.get(key, 0) + 1
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    for (message, where), n in seen.items():
        # where it arose is for the developers (the debug log), not the reader
        _log.debug("%s: %s, %d time(s), at %s", what, message, n, where)
        note(f"{what}: the computation met {_kind(message)} {_times(n)}, and its results "
             "may rest on them")


#: A numpy message's cause in words, by the words it starts with.
_KINDS = (("overflow", "numbers too large to hold"), ("divide by zero", "divisions by zero"),
          ("invalid value", "undefined values (not a number)"),
          ("underflow", "numbers too small to hold"))


def _kind(message: str) -> str:
    """What a numpy RuntimeWarning ``message`` met, in words."""
    low = message.lower()
    return next((words for key, words in _KINDS if key in low), "values it cannot compute")


def _times(n: int) -> str:
    return "once" if n == 1 else f"{n} times"

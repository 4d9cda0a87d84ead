"""numpy's and scipy's RuntimeWarnings, caught and told in the pipeline's words.

A raw ``RuntimeWarning: invalid value encountered in multiply`` on stderr,
with a library's source line, means nothing to a user. The reader masks the
values that caused them (NaN, absurd values), so in a stage they reveal a
condition the masking missed: each distinct one becomes one pipeline warning
naming the file, the stage, the pass and its time, and where it arose.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Iterator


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
        note(f"{what}: the arithmetic met invalid or overflowing values ({message}, "
             f"{n} time(s), at {where}); results of this step may rest on them")

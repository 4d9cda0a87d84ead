"""Units, words and colours of the report and the terminal, in the field's terms.

Roller operators set the vibrator in Hz or vpm (vibrations per minute, the
eccentric's rpm); soil stiffness reads in MN/m. The tables keep SI (N/m,
rad/s); only what a reader sees is converted here. Nothing here imports
numpy, so the terminal lines cost no start-up time.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence

TWO_PI = 2.0 * math.pi
#: Colours of the pass statuses; a status not listed (a newer fit) gets ``OTHER_COLOR``.
STATUS_COLORS = {"ok": "#2a7d2a", "not_identifiable": "#c08a00", "loss_of_contact": "#b03030",
                 "model_misfit": "#8a3ab9", "bad_data": "#777777", "incomplete": "#4060a0"}
OTHER_COLOR = "#444444"
#: What each status means to a site engineer (one line each).
STATUS_WORDS = {
    "ok": "k1 reported with its 95 % interval",
    "not_identifiable": "k1 cannot be told from this pass",
    "loss_of_contact": "the drum lost contact with the soil: no linear k1",
    "model_misfit": "the model does not reproduce the pass: k1, if any, with an interval over "
                    "both ends (see the message)",
    "bad_data": "the data of the pass are unusable",
    "incomplete": "the log ends inside the pass",
}
#: A pass's own prefix on its warnings (``SOURCE: pass N: ``), dropped in its row.
_PASS_PREFIX = re.compile(r"^.*?: pass \d+: ")


def status_color(status: str) -> str:
    return STATUS_COLORS.get(status, OTHER_COLOR)


def number(v: object) -> float:
    """``v`` as a float; NaN for anything empty or not a number."""
    if isinstance(v, bool) or v is None:
        return math.nan
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def hz(omega_rad_s: float) -> float:
    return omega_rad_s / TWO_PI


def vpm(omega_rad_s: float) -> float:
    """Vibrations per minute (the eccentric's rpm) of an angular frequency."""
    return omega_rad_s * 60.0 / TWO_PI


def mn_per_m(k_n_per_m: float) -> float:
    return k_n_per_m / 1e6


def fmt(x: float, digits: int = 3) -> str:
    """``x`` with ``digits`` significant digits (at least the units digit); empty for NaN."""
    if not math.isfinite(x):
        return ""
    if x == 0:
        return "0"
    if abs(x) >= 10 ** (digits - 1):
        return f"{x:.0f}"
    return f"{x:.{digits}g}" if abs(x) >= 1 else f"{x:.{digits - 1}f}"


def interval_pct(k1: float, low: float, high: float) -> str:
    """The 95 % interval as ``±x %`` of k1 (the larger side), or empty."""
    if not all(math.isfinite(v) for v in (k1, low, high)) or k1 <= 0:
        return ""
    half = max(k1 - low, high - k1) / k1 * 100.0
    return f"±{half:.2g} %" if half < 10 else f"±{half:.0f} %"


def pass_warnings(row: Mapping[str, object], result_warnings: Sequence[str] = ()) -> list[str]:
    """The warnings bearing on one pass: the pass result's list, else its row's
    ``warnings`` column (contract v2: a list, or one string of ``; ``-joined warnings);
    each without the ``SOURCE: pass N:`` prefix, first line only (no tracebacks)."""
    raw = row.get("warnings")
    if isinstance(raw, str):
        items = [w for w in raw.split("; ") if w.strip()] if raw.strip() else []
    elif isinstance(raw, list | tuple):
        items = [str(w) for w in raw if str(w).strip()]
    else:
        items = []
    # the results' whole texts first (a warning may itself hold "; "), then
    # what the row adds beyond them
    whole = [str(w) for w in result_warnings]
    items = whole + [w for w in items if not any(w in x for x in whole)]
    out = []
    for w in items:
        line = _PASS_PREFIX.sub("", str(w).splitlines()[0] if str(w) else "", count=1)
        if line and line not in out:
            out.append(line)
    return out


def status_counts_text(counts: Mapping[str, int]) -> str:
    """``11 ok, 1 loss_of_contact`` in a fixed order (ok first, unknown statuses last)."""
    order = list(STATUS_COLORS) + sorted(set(counts) - set(STATUS_COLORS))
    return ", ".join(f"{counts[s]} {s}" for s in order if counts.get(s)) or "no passes"


def plural(n: int, word: str) -> str:
    """``1 pass``, ``2 passes``, ``3 files``."""
    if n == 1:
        return f"{n} {word}"
    return f"{n} {word}" + ("es" if word.endswith("s") else "s")


def without_source(text: str, source: str) -> str:
    """A warning's first line without its leading file name (shown beside it)."""
    line = text.splitlines()[0] if text else ""
    for sep in (": ", " "):
        if line.startswith(source + sep):
            return line[len(source) + len(sep):]
    return line

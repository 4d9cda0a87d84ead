"""The report's pass tables: in the field's units, with intervals and warnings.

The headers name the unit of the values under them (k1 in MN/m, frequencies
in Hz and vpm beside rad/s); every warning bearing on a pass's k1 stands in
its row. The row's remaining columns (the contract's, and any a newer fit
adds) follow in a folded table under their own names and units.
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Mapping, Sequence

from ..units import (
    fmt,
    hz,
    interval_pct,
    mn_per_m,
    number,
    pass_warnings,
    status_color,
    vpm,
)
from ..warning_lines import in_mn_per_m

Row = Mapping[str, object]


def _k1(r: Row) -> str:
    return fmt(mn_per_m(number(r.get("k1_n_per_m"))), 4)


def _interval(r: Row) -> str:
    k1, lo, hi = (mn_per_m(number(r.get(f"{k}_n_per_m"))) for k in ("k1", "k1_low", "k1_high"))
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return ""
    return f"{fmt(lo, 4)} – {fmt(hi, 4)} ({interval_pct(k1, lo, hi)})"


def _freq(key: str, to: Callable[[float], float], digits: int = 3) -> Callable[[Row], str]:
    return lambda r: fmt(to(number(r.get(key))), digits)


def _ratio(r: Row) -> str:
    op, n3 = number(r.get("omega_op_rad_s")), number(r.get("omega_n3_rad_s"))
    return f"{op / n3:.2f}" if math.isfinite(op / n3) and n3 > 0 else ""


def _time(r: Row) -> str:
    a, b = number(r.get("t_start_s")), number(r.get("t_end_s"))
    return f"{a:.1f} – {b:.1f}" if math.isfinite(a) and math.isfinite(b) else ""


def _pct(key: str, scale: float = 1.0) -> Callable[[Row], str]:
    return lambda r: fmt(scale * number(r.get(key)), 3)


#: (header, cell text, left-aligned) of the pass table.
COLUMNS: tuple[tuple[str, Callable[[Row], str], bool], ...] = (
    ("pass", lambda r: fmt(number(r.get("pass"))), False),
    ("time (s from log start)", _time, False),
    ("status", lambda r: str(r.get("status", "")), True),
    ("k1 (MN/m)", _k1, False),
    ("k1 95 % interval (MN/m)", _interval, False),
    ("vibrator f_op (Hz)", _freq("omega_op_rad_s", hz), False),
    ("f_op (vpm)", _freq("omega_op_rad_s", vpm, 4), False),
    ("ω_op (rad/s)", _freq("omega_op_rad_s", float), False),
    ("drum-soil f_n3 (Hz)", _freq("omega_n3_rad_s", hz), False),
    ("f_op / f_n3", _ratio, False),
    ("drum a1_op (mm)", _pct("a1_op_mm"), False),
    ("chassis isolation (%)", _pct("isolation_pct"), False),
    ("steady frames with lift-off (%)", _pct("liftoff_fraction", 100.0), False),
)
#: Row keys shown (in some unit) by the main table, left out of the folded one.
SHOWN = {"pass", "t_start_s", "t_end_s", "status", "k1_n_per_m", "k1_low_n_per_m",
         "k1_high_n_per_m", "omega_op_rad_s", "omega_n3_rad_s", "a1_op_mm", "isolation_pct",
         "liftoff_fraction", "message", "warnings", "source", "advice"}


def row_id(anchor: str, pass_no: object) -> str:
    return f"{anchor}-pass-{fmt(number(pass_no))}"


def _notes_cell(r: Row, warnings: Sequence[str]) -> str:
    msg = str(r.get("message") or "")
    parts = [html.escape(in_mn_per_m(msg))] if msg else []
    parts += [f'<span class="warn">⚠ {html.escape(in_mn_per_m(w))}</span>' for w in warnings]
    return "<br>".join(parts)


def pass_table(rows: Sequence[Row], warnings: Sequence[Sequence[str]], anchor: str) -> str:
    """The file's pass table; ``warnings``: per row, the warnings bearing on it."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h, _, _ in COLUMNS)
    head += "<th>message and warnings</th>"
    body = []
    for r, w in zip(rows, warnings, strict=True):
        cells = []
        for h, cell, left in COLUMNS:
            style = ' class="t"' if left else ""
            if h == "status":
                style += f' style="color:{status_color(str(r.get("status", "")))};font-weight:bold"'
            cells.append(f"<td{style}>{html.escape(cell(r))}</td>")
        cells.append(f'<td class="t notes">{_notes_cell(r, w)}</td>')
        body.append(f'<tr id="{row_id(anchor, r.get("pass"))}">' + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def _plain(v: object) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    if isinstance(v, list | tuple):
        return "; ".join(str(x) for x in v)
    return "" if v is None else str(v)


def all_columns_table(rows: Sequence[Row]) -> str:
    """Every other column of the rows, under its own name (SI units in the name)."""
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in SHOWN and k not in keys]
    if not keys:
        return ""
    head = "<th>pass</th>" + "".join(f"<th>{html.escape(k)}</th>" for k in keys)
    body = "".join("<tr><td>" + html.escape(_plain(r.get("pass"))) + "</td>"
                   + "".join(f"<td>{html.escape(_plain(r.get(k)))}</td>" for k in keys)
                   + "</tr>" for r in rows)
    return ('<details><summary>Every other column of passes.csv for this file</summary>'
            f'<div class="wide"><table><tr>{head}</tr>{body}</table></div></details>')


def row_warnings(rows: Sequence[Row], results: Sequence[object]) -> list[list[str]]:
    """Per row, its warnings: the row's column, else the pass result's list."""
    out = []
    for i, r in enumerate(rows):
        res = results[i] if i < len(results) else None
        out.append(pass_warnings(r, getattr(res, "warnings", ()) if res is not None else ()))
    return out

"""The report's run summary: files, passes by status, the lot's curve, what needs attention.

Built from the summary data each file's section carries (:mod:`.report.page`), so
it covers exactly the sections of the report, resumed ones included.
"""

from __future__ import annotations

import html
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime

from ..units import STATUS_WORDS, number, plural, status_color, status_counts_text
from .compaction import figure_src, lot_plot, pass_points
from .tables import row_id

Data = Mapping[str, object]


def _when(t0_ns: object) -> str:
    t = int(number(t0_ns)) if math.isfinite(number(t0_ns)) else 0
    return datetime.fromtimestamp(t / 1e9, UTC).strftime("%Y-%m-%d %H:%M") if t else ""


def _passes(d: Data) -> list[Mapping[str, object]]:
    return list(d.get("passes") or [])  # type: ignore[call-overload]


def _k1_span(d: Data) -> str:
    """k1 of the ok passes first to last, per lane where the passes have lanes."""
    groups: dict[object, list[float]] = {}
    for p in _passes(d):
        k = number(p.get("k1_n_per_m")) / 1e6
        if p.get("status") == "ok" and math.isfinite(k):
            groups.setdefault(p.get("lane"), []).append(k)
    spans = [(lane, f"{ks[0]:.1f}" if len(ks) == 1 else f"{ks[0]:.1f} → {ks[-1]:.1f}")
             for lane, ks in groups.items()]
    if len(spans) == 1 and spans[0][0] is None:
        return spans[0][1]
    return "; ".join(f"lane {lane}: {text}" if lane is not None else text
                     for lane, text in spans)


def _status_cell(counts: Mapping[str, int]) -> str:
    return ", ".join(f'<span style="color:{status_color(s)}">{n} {html.escape(s)}</span>'
                     for s, n in counts.items()) or "no passes"


def _files_table(datas: Sequence[Data]) -> str:
    head = ("<tr><th>file</th><th>recorded (UTC)</th><th>log (s)</th><th>passes</th>"
            "<th>statuses</th><th>k1 of ok passes, first → last, per lane (MN/m)</th>"
            "<th>warnings</th></tr>")
    body = []
    for d in datas:
        link = f'<a href="#{html.escape(str(d["anchor"]))}">{html.escape(str(d["source"]))}</a>'
        if not d.get("ok"):
            body.append(f'<tr><td class="t">{link}</td><td colspan="6" class="t fail">cannot '
                        f'be read: {html.escape(str(d.get("reason", "")))}</td></tr>')
            continue
        counts = Counter(str(p.get("status")) for p in _passes(d))
        body.append(
            f'<tr><td class="t">{link}</td><td>{_when(d.get("t0_ns"))}</td>'
            f'<td>{number(d.get("duration_s")):.0f}</td><td>{len(_passes(d))}</td>'
            f'<td class="t">{_status_cell(counts)}</td><td>{_k1_span(d)}</td>'
            f'<td>{int(number(d.get("n_warnings")) or 0)}</td></tr>')
    return f"<table>{head}{''.join(body)}</table>"


def attention_items(datas: Sequence[Data]) -> tuple[list[tuple[str, str, str]],
                                                   list[tuple[str, str, str]]]:
    """``(passes, warnings)``, each a list of (link target, file, text): the
    passes that are not ok, then the unreadable files and the files' warning
    lines (one per cause, :mod:`.warning_lines`: the count the terminal,
    ``summary.json`` and the recording give)."""
    passes, warnings = [], []
    for d in datas:
        src, anchor = str(d["source"]), str(d["anchor"])
        if not d.get("ok"):
            warnings.append((anchor, src, f"cannot be read: {d.get('reason', '')}"))
        for p in _passes(d):
            status = str(p.get("status"))
            if status != "ok":
                why = str(p.get("message") or STATUS_WORDS.get(status, ""))
                passes.append((row_id(anchor, p.get("pass")), src,
                               f"pass {int(number(p.get('pass')))}: {status}: {why}"))
        for text, first in d.get("warning_lines") or []:  # type: ignore[attr-defined]
            target = row_id(anchor, first) if first is not None else anchor
            warnings.append((target, src, str(text)))
    return passes, warnings


def _items(items: Sequence[tuple[str, str, str]]) -> str:
    return "<ul>" + "".join(
        f'<li><a href="#{html.escape(t)}">{html.escape(src)}</a>: {html.escape(text)}</li>'
        for t, src, text in items) + "</ul>"


def run_summary(datas: Sequence[Data]) -> str:
    """The HTML of the run summary over the files' data, in report order."""
    counts: Counter = Counter()
    for d in datas:
        counts.update(str(p.get("status")) for p in _passes(d))
    n_passes = sum(counts.values())
    failed = sum(1 for d in datas if not d.get("ok"))
    n_warn = sum(int(number(d.get("n_warnings")) or 0) for d in datas) + failed
    out = ['<section id="run-summary"><h2>Run summary</h2>',
           f'<p class="story">{plural(len(datas), "file")}'
           + (f" ({failed} cannot be read)" if failed else "")
           + f", {plural(n_passes, 'pass')}: {html.escape(status_counts_text(counts))}; "
           f"{plural(n_warn, 'warning')}. Files in the order they were recorded.</p>",
           _files_table(datas)]
    src = figure_src(lot_plot([(str(d["source"]), pass_points(_passes(d))) for d in datas]))
    if src:
        out.append(f'<img alt="the lot\'s compaction curve" src="{src}">')
    passes, warnings = attention_items(datas)
    out.append(f"<h3>What needs attention: {plural(len(passes), 'pass')} not ok, "
               f"{plural(len(warnings), 'warning')}</h3>")
    if passes:
        out.append(_items(passes))
    if warnings:
        out.append(f"<p>Warnings, one line per cause and file ({len(warnings)}):</p>")
        out.append(_items(warnings))
    if not passes and not warnings:
        out.append("<p>Nothing: every pass is ok and no warning was raised.</p>")
    out.append("</section>")
    return "\n".join(out)

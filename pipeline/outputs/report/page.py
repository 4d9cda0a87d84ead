"""``report.html``: the run as a document a site manager reads, without the Rerun viewer.

At the top a run summary (files, passes by status, the lot's compaction curve,
what needs attention, each linked to its place). Then one section per file in
the order the logs were recorded: its story in a sentence, the pass table in
the field's units, the compaction curve with visible intervals, the operating
advice and the response curves the fit compared. Figures are matplotlib PNGs
embedded as base64; the page loads nothing from the network.

A file's section is made once, when the file finishes, written to a file
beside its resume record as it is drawn, and copied into the page at the end
of the run; it carries its summary data (base64 JSON in an HTML comment, its
first line), so the run summary is built from the sections alone.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
import re
import shutil
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from datetime import UTC, datetime
from typing import TextIO

from ... import __version__
from ...results.file import FileResult, PassAnalysis
from ..files import atomic_open
from ..lanes import distance_along, pass_lanes
from ..pass_view import file_sweeps
from ..units import plural, status_counts_text, without_source
from ..warning_lines import first_pass, warning_lines
from .compaction import MAX_PASS_TICKS, figure_src, pass_points
from .compaction import compaction_plot as _points_plot
from .glossary import glossary
from .map import map_section
from .response import ResponseCanvas, response_title
from .story import advice_lines as _pass_advice
from .story import story_lanes
from .summary import run_summary
from .tables import all_columns_table, pass_table, row_warnings
from .track import TrackCanvas, has_track, track_title

__all__ = ["MAX_PASS_TICKS", "ResponseCanvas", "Section", "advice_lines", "compaction_figure",
           "compaction_plot", "file_section", "report_html", "response_figure", "write_report",
           "write_section"]

CSS = """body{font-family:sans-serif;margin:1.5em;max-width:1250px;color:#222}
table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right;vertical-align:top}
td.t{text-align:left}th{background:#eee}.warn{color:#8a5a00}.fail{color:#b03030}
td.notes{max-width:26em;font-size:0.95em}.wide{overflow-x:auto}
img{max-width:100%}h2{border-bottom:2px solid #ccc;margin-top:2em}.story{font-size:1.05em}
.caption{font-size:0.85em;color:#444;max-width:60em}:target{background:#fff3c4}
figure.pass{display:inline-block;vertical-align:top;margin:0.4em 1em 0.4em 0}
figure.pass figcaption{font-size:0.85em;max-width:38em;margin-bottom:0.2em}
div.pair{display:flex;flex-wrap:wrap;align-items:flex-start}
p.notrack{font-size:0.85em;color:#555;max-width:30em;margin:2.5em 1em}
dl.glossary dt{font-weight:bold;float:left;clear:left;width:9em}
dl.glossary dd{margin-left:10em;margin-bottom:0.3em;font-size:0.9em}
ul.verdict li.ok b{color:#287d28}ul.verdict li.fail b{color:#b03030}"""
#: Marks a section's summary data (base64 JSON) inside an HTML comment.
DATA_MARK = "report-data:"
_DATA = re.compile(r"<!-- " + DATA_MARK + r"([A-Za-z0-9+/=]*) -->")
#: Characters per read when a section's file is copied into the page.
COPY_CHARS = 1 << 20
RESPONSE_CAPTION = (
    "Points: the measured order-1 drum envelope of the run-up and the run-down. Solid "
    "lines: the model's envelope at the fitted k1 and c1, driven by the same tracked "
    "excitation; these two are what the fit compares. Dashed grey: the steady-state "
    "response at the fitted k1, not what the fit compares: a sweep through the resonance "
    "lasting about a second never settles to it, so the measured peak sits lower and "
    "off to the side. Dotted: the natural frequencies at the fitted k1. Passes without "
    "a reported k1 show the measured envelope only.")


def anchor_of(fr: FileResult) -> str:
    """The section's id: the file name made safe, with a piece of its sha256."""
    slug = re.sub(r"[^A-Za-z0-9]+", "-", fr.source).strip("-").lower() or "input"
    return f"file-{slug}-{(fr.sha256 or 'nosha')[:8]}"


def compaction_plot(fr: FileResult, lanes=None):
    """The file's compaction curve (a matplotlib Figure, not yet drawn), lane by
    lane where ``lanes`` (:func:`.lanes.pass_lanes`) are known; None when no
    pass has a k1."""
    rows = [_row(p) for p in fr.passes]
    if lanes is not None:
        rows = [{**r, "lane": lane} for r, lane in zip(rows, lanes, strict=True)]
    title = f"{fr.source}: compaction curve" + (", lane by lane" if lanes else "")
    return _points_plot(pass_points(rows), title)


def compaction_figure(fr: FileResult, lanes=None) -> str | None:
    """:func:`compaction_plot` as a PNG data URL, or None."""
    return figure_src(compaction_plot(fr, lanes))


def response_figure(p: PassAnalysis, canvas: ResponseCanvas | None = None) -> str | None:
    """Measured and (with a k1) model envelopes of one pass; see :class:`ResponseCanvas`."""
    return (canvas or ResponseCanvas([p])).draw(p)


def _row(p: PassAnalysis) -> dict[str, object]:
    row = dict(p.result.row)
    row.setdefault("pass", p.result.pass_no)
    row.setdefault("status", p.result.status)
    return row


def advice_lines(fr: FileResult, lanes=None) -> list[str]:
    """The operating advice: one recommendation per pass, lane by lane
    (:func:`.report.story.advice_lines`)."""
    return _pass_advice(fr, lanes)


def _when(t0_ns: int) -> str:
    if not t0_ns:
        return ""
    return datetime.fromtimestamp(t0_ns / 1e9, UTC).strftime("%Y-%m-%d %H:%M UTC")


def _story(fr: FileResult, rows: Sequence[Mapping[str, object]], lanes=None) -> str:
    """The file in two sentences: when, how long, passes by status, k1 first to
    last of each lane (in file order without position)."""
    counts = Counter(str(r.get("status", "")) for r in rows)
    when = _when(fr.t0_ns)
    text = (f"Recorded {when}, " if when else "") + (
        f"{fr.duration_s:.0f} s of log, {plural(len(rows), 'pass')}: {status_counts_text(counts)}.")
    text += story_lanes(fr, rows, lanes)
    return f'<p class="story">{html.escape(text)}</p>'


def _file_data(fr: FileResult, rows, warnings, anchor: str, lanes=None) -> str:
    """The section's summary data, as an HTML comment the run summary reads back:
    the passes (with their lanes), and the file's warning lines (:mod:`.warning_lines`,
    the count every output shows) with the first pass each covers."""
    keys = ("pass", "status", "k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m", "message")
    passes = [{**{k: r.get(k) for k in keys}, "warnings": list(w),
               "lane": None if lanes is None else lanes[i]}
              for i, (r, w) in enumerate(zip(rows, warnings, strict=True))]
    lines = warning_lines(fr.warnings, fr.source)
    doc = {"source": fr.source, "anchor": anchor, "t0_ns": int(fr.t0_ns), "ok": fr.ok,
           "reason": fr.reason, "duration_s": fr.duration_s, "passes": passes,
           "warning_lines": [[without_source(w, fr.source), first_pass(w, fr.source)]
                             for w in lines],
           "n_warnings": len(lines), "compaction": getattr(fr.compaction, "message", "")}
    text = json.dumps(doc, allow_nan=True, default=str)
    return f"<!-- {DATA_MARK}{base64.b64encode(text.encode()).decode('ascii')} -->"


TRACK_CAPTION = ("Beside each: the stiffness track, k1 every 0.1 s of steady operation "
                 "from the drum's amplitude (or, with the phase pulse, its response to the "
                 "force), with its 95 % interval; weak points are where that interval reaches "
                 "beyond ±25 % of k1: too wide to tell one pass from the next.")


def _figure(src: str | None, alt: str, caption: str) -> list[str]:
    """An embedded figure under its caption (the title, as text a reader can search)."""
    if not src:
        return []
    return [f'<figure class="pass"><figcaption>{html.escape(caption)}</figcaption>'
            f'<img alt="{html.escape(alt)}" src="{src}"></figure>']


def _distance(fr: FileResult):
    """Metres along the lane at log times for a pass (None without position)."""
    lot = fr.lot_map
    if lot is None:
        return None
    return lambda p, t: distance_along(lot.track, t, p.window.t_start_s)


def _no_track(p: PassAnalysis) -> str:
    why = ("its stiffness track has no point with a value" if p.result.track is not None
           else "no stiffness track: " + (p.result.message or p.result.status))
    return f'<p class="notrack">pass {p.result.pass_no}: {html.escape(why)}</p>'


def _responses(fr: FileResult, sweeps=None) -> Iterator[str]:
    """The response-curve heading, caption and each pass's pair of figures
    (response, track) in a row of its own, drawn one at a time (the caller
    writes each before the next is drawn)."""
    if sweeps is None:
        sweeps = file_sweeps(fr)
    canvas = ResponseCanvas(fr.passes, sweeps)
    distance = _distance(fr)
    tracks = TrackCanvas(fr.passes, distance)
    yield "<h3>Response curves: what the fit compares, and k1 along each pass</h3>"
    yield f'<p class="caption">{html.escape(RESPONSE_CAPTION)} {html.escape(TRACK_CAPTION)}</p>'
    for p, s in zip(fr.passes, sweeps, strict=True):
        n = p.result.pass_no
        pair = _figure(canvas.draw(p, s), f"pass {n} response", response_title(p))
        # a pass without a track keeps its row: no later figure moves out of its pair
        pair += (_figure(tracks.draw(p), f"pass {n} stiffness track", track_title(p, distance))
                 if has_track(p) else [_no_track(p)])
        yield '<div class="pair">' + "".join(pair) + "</div>"


def write_section(fh: TextIO, fr: FileResult, rows: Sequence[Mapping[str, object]],
                  sweeps=None) -> None:
    """Write the report's section of one input into the text file ``fh``.

    Each piece (a pass's figures among them) is written as it is made, so the
    section (about 9 MB of base64 PNGs per hour of log) is never held whole.
    ``sweeps``: each pass's sweep envelopes (:attr:`.pass_view.PassView.sweeps`), when
    the caller has them. The text is :func:`file_section`'s.
    """
    pieces = _section_pieces(fr, rows, sweeps)
    fh.write(next(pieces))
    for piece in pieces:
        fh.write("\n")
        fh.write(piece)


def file_section(fr: FileResult, rows: Sequence[Mapping[str, object]], sweeps=None) -> str:
    """The report's section of one input as text (see :func:`write_section`)."""
    buf = io.StringIO()
    write_section(buf, fr, rows, sweeps)
    return buf.getvalue()


def _section_pieces(fr: FileResult, rows: Sequence[Mapping[str, object]],
                    sweeps=None) -> Iterator[str]:
    """The section's pieces in order, made one at a time (joined by newlines)."""
    anchor = anchor_of(fr)
    lanes = pass_lanes(fr) if fr.ok else None
    warnings = row_warnings(rows, [p.result for p in fr.passes])
    yield _file_data(fr, rows, warnings, anchor, lanes)
    yield f'<h2 id="{anchor}">{html.escape(fr.source)}</h2>'
    if not fr.ok:
        yield f'<p class="fail">Cannot be read: {html.escape(fr.reason)}</p>'
        return
    yield _story(fr, rows, lanes)
    yield pass_table(rows, warnings, anchor)
    src = compaction_figure(fr, lanes)
    yield (f'<img alt="compaction curve" src="{src}">' if src else
           "<p>No compaction curve: no pass of this file has a k1.</p>")
    yield from map_section(fr)
    advice = advice_lines(fr, lanes)
    yield "<h3>Operating advice: one recommendation per pass</h3>"
    yield ("<ul>" + "".join(f"<li>{html.escape(a)}</li>" for a in advice) + "</ul>"
           if advice else "<p>No advice: no pass was fitted.</p>")
    yield from _responses(fr, sweeps)
    lines = warning_lines(fr.warnings, fr.source)
    if lines:
        yield f"<h3>Warnings ({len(lines)}, one per cause)</h3><ul>" + "".join(
            f'<li class="warn">{html.escape(without_source(w, fr.source))}</li>'
            for w in lines) + "</ul>"
    yield all_columns_table(rows)
    yield (f"<p class=\"caption\">sha256 <code>{html.escape(fr.sha256)}</code>; machine "
           f"from {html.escape(fr.machine_source or 'n/a')}</p>")


#: A section as text, or the file holding it (written by :func:`write_section`).
Section = str | os.PathLike


def section_data(section: str) -> dict[str, object] | None:
    """The summary data a section carries, or None (a section of an older run)."""
    m = _DATA.search(section)
    if m is None:
        return None
    try:
        return json.loads(base64.b64decode(m.group(1)))
    except ValueError:
        return None


def _section_head(section: Section) -> str:
    """The section's text, or the first line of its file: where its summary data is."""
    if isinstance(section, str):
        return section
    with open(section, encoding="utf-8", newline="") as fh:
        return fh.readline()


def _recorded_order(sections: Sequence[Section]) -> list[tuple[Section, dict | None]]:
    """Sections in the order the logs were recorded; unreadable inputs last."""
    items = [(s, section_data(_section_head(s))) for s in sections]

    def key(item):
        d = item[1] or {}
        t0 = int(d.get("t0_ns") or 0)
        # a log without a recorded start time (a CSV export) after the dated ones
        return (not d.get("ok", False), t0 == 0, t0, str(d.get("source", "")))

    return sorted(items, key=key)


def _write_page(fh: TextIO, sections: Sequence[Section], first: str = "") -> None:
    """The report page into ``fh``: the head, ``first`` (the site's lots and map,
    :mod:`.report.site`), the run summary, then each section (a file's copied
    piece by piece), one newline between pieces."""
    ordered = _recorded_order(sections)
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             "<title>Roller field test report</title>", f"<style>{CSS}</style>",
             "</head><body>", "<h1>Roller field test report</h1>",
             f'<p class="caption">pipeline {html.escape(__version__)}. Soil stiffness k1 in '
             "MN/m with its 95 % interval; vibrator frequency in Hz and vpm (vibrations per "
             "minute) beside rad/s. passes.csv holds every column in SI units.</p>",
             *([first] if first else []), run_summary([d for _, d in ordered if d is not None]), glossary()]
    fh.write("\n".join(parts))
    for section, _ in ordered:
        fh.write("\n")
        if isinstance(section, str):
            fh.write(section)
        else:
            with open(section, encoding="utf-8", newline="") as src:
                shutil.copyfileobj(src, fh, COPY_CHARS)
    fh.write("\n</body></html>\n")


def report_html(sections: Sequence[Section], first: str = "") -> str:
    """The HTML text of the report from the inputs' sections (texts or files)."""
    buf = io.StringIO()
    _write_page(buf, sections, first)
    return buf.getvalue()


def write_report(out_dir: str | os.PathLike, sections: Sequence[Section],
                 first: str = "") -> None:
    """Write ``DIR/report.html`` atomically, streamed: the sections (texts, or
    files from :func:`write_section`) are never held together; ``first``
    opens the page (the site's lots and map)."""
    path = os.path.join(os.fspath(out_dir), "report.html")
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        _write_page(fh, sections, first)

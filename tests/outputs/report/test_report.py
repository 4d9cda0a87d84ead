"""report.html: self-contained, a run summary, field units, warnings in rows, honest figures."""

from __future__ import annotations

import base64
import dataclasses
import io
import math
import re

import numpy as np
import pytest

from pipeline.outputs.report.page import (
    file_section,
    report_html,
    section_data,
    write_report,
    write_section,
)
from pipeline.outputs.tables.passes import pass_row
from pipeline.outputs.tables.summary import input_entry
from pipeline.results.file import FileResult
from tests.outputs import synthetic


def _section(fr: FileResult) -> str:
    return file_section(fr, [pass_row(p.result) for p in fr.passes])


def _with_rows(fr: FileResult, **changes_by_pass) -> FileResult:
    """``fr`` with some pass rows changed: ``p2={"status": ...}``."""
    passes = []
    for p in fr.passes:
        ch = changes_by_pass.get(f"p{p.result.pass_no}", {})
        row = {**p.result.row, **ch}
        res = dataclasses.replace(p.result, row=row, status=str(row["status"]),
                                  message=str(row.get("message", "")))
        passes.append(dataclasses.replace(p, result=res))
    return dataclasses.replace(fr, passes=tuple(passes))


def _ids_and_links(text: str) -> tuple[set[str], list[str]]:
    return set(re.findall(r'id="([^"]+)"', text)), re.findall(r'href="#([^"]+)"', text)


def test_report_is_self_contained(tmp_path, file_result):
    failed = FileResult(source="bad.mcap", path="bad.mcap", sha256="", status="failed",
                        reason="bad.mcap: not an MCAP file")
    write_report(tmp_path, [_section(file_result), _section(failed)])
    text = (tmp_path / "report.html").read_text()
    assert not re.search(r"https?://", text)
    # nothing but embedded images and links inside the page
    assert not re.search(r'src="(?!data:)', text)
    assert not re.search(r'href="(?!#)', text)
    ids, links = _ids_and_links(text)
    assert links and set(links) <= ids  # every link lands somewhere
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', text)
    # the lot's curve, the file's compaction curve and one response figure per pass
    assert len(images) == 2 + len(file_result.passes)
    assert all(base64.b64decode(i)[:8] == b"\x89PNG\r\n\x1a\n" for i in images)
    assert "not_identifiable" in text and "sweep too fast" in text
    assert "keep compacting" in text  # the advice column
    assert "Cannot be read: bad.mcap: not an MCAP file" in text


def test_run_summary_counts_and_links_everything_that_needs_attention(file_result):
    fr = _with_rows(file_result, p2={"status": "model_misfit", "message": "the model misses",
                                     "warnings": ["drum clipped at 50 g"]})
    text = report_html([_section(fr)])
    summary = text[text.index('id="run-summary"'):text.index("</section>")]
    assert "2 passes: 1 ok, 1 model_misfit" in summary
    items = re.findall(r'<li><a href="#([^"]+)">[^<]+</a>: ([^<]+)</li>', summary)
    texts = [t for _, t in items]
    # the status that did not exist when this was written; the row's warning in its row
    assert any("pass 2: model_misfit: the model misses" in t for t in texts)
    row = text[text.index('-pass-2"><td>'):]
    assert "drum clipped at 50 g" in row[:row.index("</tr>")]
    # the file's warnings, one line per cause: as many as summary.json counts
    n = len(input_entry(fr, "x.rrd")["warnings"])
    assert f"{n} warning" in summary
    ids, _ = _ids_and_links(text)
    assert all(target in ids for target, _ in items)
    assert any(target.endswith("-pass-2") for target, _ in items)


def test_files_are_in_the_order_they_were_recorded(file_result):
    late = dataclasses.replace(file_result, source="a_late.mcap", sha256="cd" * 32,
                               t0_ns=2_000_000_000_000_000_000)
    early = dataclasses.replace(file_result, source="z_early.mcap", sha256="ef" * 32,
                                t0_ns=1_000_000_000_000_000_000)
    failed = FileResult(source="0_bad.mcap", path="0_bad.mcap", sha256="", status="failed",
                        reason="not an MCAP file")
    text = report_html([_section(failed), _section(late), _section(early)])
    heads = re.findall(r"<h2 id=\"file-[^\"]+\">([^<]+)</h2>", text)
    assert heads == ["z_early.mcap", "a_late.mcap", "0_bad.mcap"]


def _table_cells(section: str) -> tuple[list[str], list[list[str]]]:
    table = section[section.index("<table>"):section.index("</table>")]
    heads = re.findall(r"<th>([^<]*)</th>", table)
    rows = [re.findall(r"<td[^>]*>(.*?)</td>", r) for r in re.findall(r"<tr id=[^>]*>(.*?)</tr>",
                                                                       table)]
    return heads, rows


def test_pass_table_in_field_units(file_result):
    heads, rows = _table_cells(_section(file_result))
    row = file_result.passes[0].result.row
    cell = dict(zip(heads, rows[0], strict=False))
    assert float(cell["k1 (MN/m)"]) == pytest.approx(row["k1_n_per_m"] / 1e6, rel=1e-3)
    lo, hi = (float(x) for x in re.findall(r"[\d.]+", cell["k1 95 % interval (MN/m)"])[:2])
    assert (lo, hi) == (pytest.approx(row["k1_low_n_per_m"] / 1e6, rel=1e-3),
                        pytest.approx(row["k1_high_n_per_m"] / 1e6, rel=1e-3))
    assert "±10 %" in cell["k1 95 % interval (MN/m)"]
    w = row["omega_op_rad_s"]
    assert float(cell["vibrator f_op (Hz)"]) == pytest.approx(w / (2 * math.pi), rel=1e-2)
    assert float(cell["f_op (vpm)"]) == pytest.approx(w * 60 / (2 * math.pi), rel=1e-3)
    assert float(cell["ω_op (rad/s)"]) == pytest.approx(w, rel=1e-3)
    assert not any("n_per_m" in h for h in heads)


@pytest.mark.parametrize("column", [["lift-off likely at 2586 rpm"], "lift-off likely at 2586 rpm",
                                    None])
def test_every_warning_on_a_pass_reaches_its_row(file_result, column):
    changes = {} if column is None else {"warnings": column}
    fr = _with_rows(file_result, p1=changes)
    if column is None:  # no warnings column (contract v1): the pass result's list
        res = dataclasses.replace(fr.passes[0].result, warnings=(
            "synthetic.mcap: pass 1: lift-off likely at 2586 rpm",))
        fr = dataclasses.replace(fr, passes=(dataclasses.replace(fr.passes[0], result=res),
                                             *fr.passes[1:]))
    _, rows = _table_cells(_section(fr))
    assert "lift-off likely at 2586 rpm" in rows[0][-1]
    assert "synthetic.mcap: pass 1" not in rows[0][-1]  # the row says which pass it is
    assert "no k1" in rows[1][-1]  # pass 2's own warning


def test_extra_columns_are_shown_under_their_names(file_result):
    fr = _with_rows(file_result, p1={"k1_budget_tracking_pct": 0.042})
    section = _section(fr)
    assert "k1_budget_tracking_pct" in section and "0.042" in section


def test_a_section_without_summary_data_still_appears():
    """A section kept by an earlier version's resume record has no data comment."""
    text = report_html(["<h2>old.mcap</h2><p>old section</p>"])
    assert "old section" in text and 'id="run-summary"' in text
    assert section_data("<h2>old.mcap</h2>") is None


def _drawn_points(fig):
    ax = fig.axes[0]
    pts = []
    for line in ax.lines:
        x, y = line.get_xdata(), line.get_ydata()
        pts += [(float(a), float(b)) for a, b in zip(x, y, strict=True)]
    return ax, pts


def test_compaction_curve_marks_gaps_and_shows_intervals(file_result):
    from pipeline.outputs.report.page import compaction_plot

    fig = compaction_plot(file_result)
    fig.canvas.draw()
    ax, pts = _drawn_points(fig)
    # pass 2 has no k1: no point of it anywhere, and nothing at k1 = 0
    assert not any(x == 2 for x, _ in pts)
    assert not any(y == 0 for _, y in pts)
    assert any("pass 2: not_identifiable" in t.get_text() for t in ax.texts)
    # pass 1's interval bar spans its 95 % interval (MN/m)
    row = file_result.passes[0].result.row
    bars = [seg for coll in ax.collections for seg in getattr(coll, "get_segments", list)()]
    spans = [(float(s[0][1]), float(s[1][1])) for s in bars if len(s) == 2 and s[0][0] == 1]
    assert (pytest.approx(row["k1_low_n_per_m"] / 1e6), pytest.approx(row["k1_high_n_per_m"]
                                                                      / 1e6)) in spans
    assert ax.get_ylim()[1] > row["k1_high_n_per_m"] / 1e6
    assert any("±10 %" in t.get_text() for t in ax.texts)  # the interval in words


def test_no_compaction_figure_without_any_k1(file_result):
    from pipeline.outputs.report.page import compaction_plot

    fr = _with_rows(file_result, p1={"status": "not_identifiable", "k1_n_per_m": np.nan,
                                     "k1_low_n_per_m": np.nan, "k1_high_n_per_m": np.nan})
    assert compaction_plot(fr) is None
    assert "no pass of this file has a k1" in _section(fr)


def test_compaction_figure_of_many_passes(file_result):
    """Sixty passes: one image, the pass axis thinned to readable integer ticks."""
    from pipeline.outputs.report.page import MAX_PASS_TICKS, compaction_figure, compaction_plot

    many = []
    for n in range(1, 61):
        p = file_result.passes[(n - 1) % len(file_result.passes)]
        row = {**p.result.row, "pass": n}
        many.append(dataclasses.replace(p, result=dataclasses.replace(p.result, pass_no=n,
                                                                      row=row)))
    fr = dataclasses.replace(file_result, passes=tuple(many))
    png = base64.b64decode(compaction_figure(fr).split(",", 1)[1])
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    fig = compaction_plot(fr)
    fig.canvas.draw()
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    ticks = [t for t in ax.get_xticks() if lo <= t <= hi]
    assert 3 <= len(ticks) <= MAX_PASS_TICKS
    assert all(float(t).is_integer() for t in ticks)
    # every pass with k1 is drawn (30 of them), every other one named as a gap
    _, pts = _drawn_points(fig)
    assert {x for x, _ in pts} >= set(range(1, 61, 2))
    assert sum("not_identifiable" in t.get_text() for t in ax.texts) == 30


def test_model_envelope_matches_the_measured_one_at_the_true_k1(file_result):
    """The synthetic log is the exact model at K1, C1: rebuilt like the fit's, the
    model's envelope follows the measured one there, and not at a wrong k1."""

    p = file_result.passes[0]
    assert p.result.row["k1_n_per_m"] == synthetic.K1
    sweeps = synthetic.compared(file_result, p)
    assert [s.direction for s in sweeps] == ["run_up", "run_down"]
    wrong = _with_rows(file_result, p1={"k1_n_per_m": 1.5 * synthetic.K1})
    for s, w in zip(sweeps, synthetic.compared(wrong, wrong.passes[0]), strict=True):
        near = s.omega_rad_s > 60  # clear of the low-pass corner at the sweep's start
        err = np.abs(s.simulated_a1_m - s.measured_a1_m)[near] / np.nanmax(s.measured_a1_m)
        err_wrong = np.abs(w.simulated_a1_m - w.measured_a1_m)[near] / np.nanmax(w.measured_a1_m)
        assert np.nanmax(err) < 0.03, np.nanmax(err)
        assert np.nanmax(err_wrong) > 5 * np.nanmax(err)


def test_no_model_is_drawn_where_no_k1_is_reported(file_result):
    """A loss_of_contact pass keeps the fit's steady-state curve as an extra, but
    reports no k1: its figure shows the measured envelope only."""
    from pipeline.outputs.report.response import ResponseCanvas, response_title

    fr = _with_rows(file_result, p1={"status": "loss_of_contact", "k1_n_per_m": np.nan,
                                     "k1_linear_n_per_m": synthetic.K1})
    p = fr.passes[0]
    assert p.result.fitted_curve is not None and synthetic.compared(fr, p) == ()
    canvas = ResponseCanvas(fr.passes)
    drawn = canvas._lines(p, ())
    assert drawn and all(line.get_linestyle() == "None" for line in drawn)  # points only
    assert canvas.draw(p) is not None
    assert "no k1 reported" in response_title(p)
    # the figure's title is its caption in the page
    assert "<figcaption>pass 1: loss_of_contact; no k1 reported" in _section(fr)


def test_a_reused_response_canvas_leaves_no_trace_of_the_previous_pass(file_result):
    """Each pass's figure drawn on the file's shared canvas is the figure a fresh
    canvas draws for it alone."""
    from pipeline.outputs.report.page import ResponseCanvas

    sweeps = [synthetic.compared(file_result, p) for p in file_result.passes]
    passes = list(zip(file_result.passes, sweeps, strict=True))
    shared = ResponseCanvas(file_result.passes, sweeps)
    for order in (passes, passes[::-1]):
        for p, s in order:
            assert shared.draw(p, s) == ResponseCanvas(file_result.passes, sweeps).draw(p, s)


def _against_a_full_draw(canvas, png_url: str) -> np.ndarray:
    """The blitted figure's pixels, checked against the same figure with every
    artist drawn by a full draw (up to antialiasing at overlaps)."""
    from PIL import Image

    blit = np.asarray(Image.open(io.BytesIO(base64.b64decode(png_url.split(",", 1)[1]))))
    for a in canvas._dynamic:
        a.set_animated(False)
    canvas.fig.canvas.draw()
    full = np.asarray(canvas.fig.canvas.buffer_rgba())
    assert blit.shape == full.shape
    differ = np.any(blit != full, axis=2)
    assert differ.mean() < 0.002, differ.mean()
    return blit


def test_blitted_pass_figure_shows_what_a_full_draw_shows(file_result):
    """The kept background plus the pass's own artists is the figure matplotlib
    draws whole with the same artists (pixels, up to antialiasing at overlaps)."""

    from pipeline.outputs.report.page import ResponseCanvas

    p = file_result.passes[0]
    sweeps = synthetic.compared(file_result, p)
    canvas = ResponseCanvas([p], [sweeps])
    blit = _against_a_full_draw(canvas, canvas.draw(p, sweeps))
    # and the pass's data are in it: the run-up model line's dark blue pixels
    rgb = blit[..., :3].astype(int)
    assert np.count_nonzero(np.abs(rgb - (11, 61, 145)).sum(axis=2) < 60) > 200


def _with_track(fr: FileResult, k1_n_per_m: float) -> FileResult:
    """``fr`` with a stiffness track on each pass: k1 rising by half along the pass
    (up to the axes' upper right corner), a ±5 % band, some weak points."""
    from pipeline.results.fit import StiffnessTrack

    passes = []
    for p in fr.passes:
        t = 5.0 + 0.1 * np.arange(40)
        k1 = (k1_n_per_m * (1.0 + 0.5 * np.arange(40) / 39)
              * (1.0 + 0.02 * np.sin(p.result.pass_no * t)))
        flag = np.where(np.arange(40) % 7 == 0, "weak", "good")
        tr = StiffnessTrack(t_s=t, k1_n_per_m=k1, k1_low_n_per_m=0.95 * k1,
                            k1_high_n_per_m=1.05 * k1, c1_ns_per_m=np.full(40, 1e5),
                            omega_rad_s=np.full(40, 180.0), evidence="amplitude", flag=flag,
                            resolution_s=0.1)
        passes.append(dataclasses.replace(p, result=dataclasses.replace(p.result, track=tr)))
    return dataclasses.replace(fr, passes=tuple(passes))


def test_track_figure_is_the_passes_own_whatever_was_drawn_before(file_result):
    """A track figure on the file's canvas (one k1 scale, redrawn per pass) is
    the same whatever passes were drawn before; its title is the caption."""

    from PIL import Image

    from pipeline.outputs.report.track import TrackCanvas, track_title

    fr = _with_track(file_result, synthetic.K1)
    first = TrackCanvas(fr.passes).draw(fr.passes[0])
    canvas = TrackCanvas(fr.passes)
    for p in fr.passes:  # then the first again: nothing left of the others
        canvas.draw(p)
    again = canvas.draw(fr.passes[0])
    assert again == first
    blit = np.asarray(Image.open(io.BytesIO(base64.b64decode(again.split(",", 1)[1]))))
    rgb = blit[..., :3].astype(int)  # the k1 line's dark green pixels
    assert np.count_nonzero(np.abs(rgb - (20, 110, 60)).sum(axis=2) < 60) > 100
    assert track_title(fr.passes[0]).startswith("pass 1 (ok): k1 along the pass (amplitude")
    assert "<figcaption>pass 1 (ok): k1 along the pass (amplitude" in _section(fr)


class _Pieces(io.StringIO):
    """A text file that remembers the length of each write."""

    def __init__(self):
        super().__init__()
        self.sizes: list[int] = []

    def write(self, s: str) -> int:
        self.sizes.append(len(s))
        return super().write(s)


def test_a_section_is_written_a_figure_at_a_time(file_result):
    """The section of a long log is never held whole: each figure is written
    before the next is drawn, and the text is the section's."""
    fh = _Pieces()
    write_section(fh, file_result, [pass_row(p.result) for p in file_result.passes])
    text = fh.getvalue()
    assert text == _section(file_result)
    n_figures = text.count("<img ")
    assert n_figures >= 3
    assert max(fh.sizes) < len(text) / 2


def test_report_streamed_from_section_files_is_the_report_of_their_texts(tmp_path,
                                                                         file_result):
    failed = FileResult(source="bad.mcap", path="bad.mcap", sha256="cd" * 32, status="failed",
                        reason="bad.mcap: not an MCAP file")
    texts = [_section(failed), _section(file_result), "<h2>old.mcap</h2><p>old section</p>"]
    files = []
    for i, text in enumerate(texts[:2]):
        path = tmp_path / f"s{i}.section.html"
        path.write_text(text, encoding="utf-8", newline="")
        files.append(path)
    out = tmp_path / "out"
    out.mkdir()
    write_report(out, [*files, texts[2]])
    assert (out / "report.html").read_bytes() == report_html(texts).encode("utf-8")
    assert report_html([*files, texts[2]]) == report_html(texts)

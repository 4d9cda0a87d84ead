"""report.html: self-contained, the pass table, figures, advice, failed inputs."""

from __future__ import annotations

import base64
import io
import re

import numpy as np

from pipeline.outputs.file_result import FileResult
from pipeline.outputs.report import file_section, write_report
from pipeline.outputs.tables import pass_row


def test_report_is_self_contained(tmp_path, file_result):
    rows = [pass_row(p.result) for p in file_result.passes]
    failed = FileResult(source="bad.mcap", path="bad.mcap", sha256="", status="failed",
                        reason="bad.mcap: not an MCAP file")
    write_report(tmp_path, [file_section(file_result, rows), file_section(failed, [])])
    text = (tmp_path / "report.html").read_text()
    assert not re.search(r"https?://", text)
    assert not re.search(r'(src|href)="(?!data:)', text)
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', text)
    # the compaction curve and one response figure per pass
    assert len(images) == 1 + len(file_result.passes)
    assert all(base64.b64decode(i)[:8] == b"\x89PNG\r\n\x1a\n" for i in images)
    assert "not_identifiable" in text and "sweep too fast" in text
    assert "20.00" in text  # k1 of pass 1 in MN/m
    assert "keep compacting" in text  # the advice column
    assert "Cannot be read: bad.mcap: not an MCAP file" in text


def test_a_reused_response_canvas_leaves_no_trace_of_the_previous_pass(file_result):
    """Each pass's figure drawn on the file's shared canvas is the figure a fresh
    canvas draws for it alone."""
    from pipeline.outputs.report import ResponseCanvas

    passes = [p for p in file_result.passes if p.curves or p.result.fitted_curve is not None]
    assert len(passes) >= 2
    shared = ResponseCanvas(file_result.passes)
    for order in (passes, passes[::-1]):
        for p in order:
            assert shared.draw(p) == ResponseCanvas(file_result.passes).draw(p)


def test_blitted_pass_figure_shows_what_a_full_draw_shows(file_result):
    """The kept background plus the pass's own artists is the figure matplotlib
    draws whole with the same artists (pixels, up to antialiasing at overlaps)."""
    from PIL import Image

    from pipeline.outputs.report import ResponseCanvas

    p = next(p for p in file_result.passes if p.curves and p.result.fitted_curve is not None)
    canvas = ResponseCanvas(file_result.passes)
    blit = np.asarray(Image.open(io.BytesIO(base64.b64decode(canvas.draw(p).split(",", 1)[1]))))
    for a in canvas._dynamic:  # the same figure, every artist drawn by a full draw
        a.set_animated(False)
    canvas.fig.canvas.draw()
    full = np.asarray(canvas.fig.canvas.buffer_rgba())
    assert blit.shape == full.shape
    differ = np.any(blit != full, axis=2)
    assert differ.mean() < 0.002, differ.mean()
    # and the pass's data are in it: the fitted line's black pixels inside the axes
    assert np.count_nonzero(np.all(blit[..., :3] < 40, axis=2)) > 200


def test_compaction_figure_of_many_passes(file_result):
    """Sixty passes: one image, the pass axis thinned to readable integer ticks."""
    import dataclasses

    from pipeline.outputs.report import MAX_PASS_TICKS, compaction_figure, compaction_plot

    many = []
    for n in range(1, 61):
        p = file_result.passes[(n - 1) % len(file_result.passes)]
        many.append(dataclasses.replace(p, result=dataclasses.replace(p.result, pass_no=n)))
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
    # every pass is drawn: one point (or cross) per pass
    assert sum(len(line.get_xdata()) for line in ax.lines if line.get_xdata() is not None
               and len(line.get_xdata())) >= 60

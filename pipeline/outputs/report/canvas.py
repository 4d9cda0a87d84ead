"""Figures of the report: matplotlib on Agg canvases (no pyplot), embedded as PNG.

Figures are made at the resolution they are saved at and drawn once each, so
a report of many passes stays quick. The per-pass figures go further (see
:class:`.ResponseCanvas`): their axes are drawn once per file and kept as a
background; each pass draws only its lines. Text is what costs: matplotlib's
Agg backend lays out and rasterizes every glyph of a text artist on each draw
(about 0.1 ms a glyph), so text that does not change is never drawn again:
legends stand outside the axes, in the kept background, a label that moves
with the data is pasted from a stamp rendered once (:class:`Stamp`), and a
pass's title is the figure's HTML caption.
"""

from __future__ import annotations

import base64
import struct
import zlib

import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.figure import Figure

#: Resolution of the embedded figures (dots per inch); the figures are made at
#: it, so saving them never re-lays out the text for another one.
DPI = 90
#: zlib level of the PNGs: these are small line plots, and zlib's default
#: level costs more time than it saves bytes.
PNG_COMPRESS_LEVEL = 1
#: Pixels of margin kept around an artist's extent: its antialiased edges.
EDGE_PX = 2


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure on its own Agg canvas (no pyplot state to close)."""
    fig = Figure(figsize=figsize, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def png(fig: Figure) -> str:
    """The figure as a base64 PNG data URL: drawn once on its Agg canvas and
    encoded straight from the canvas buffer."""
    fig.canvas.draw()
    return encode(fig.canvas)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data)))


def png_bytes(rgba: np.ndarray) -> bytes:
    """An 8-bit RGBA image (rows, columns, 4) as PNG file bytes.

    Every row is written unfiltered: on these line plots (mostly flat white,
    thin antialiased lines) zlib alone packs them smaller than Pillow's
    per-row filter choice does, in less than half the time. The alpha channel
    stays: dropping it is a strided copy that costs more than compressing it.
    """
    h, w = rgba.shape[:2]
    rows = np.empty((h, 1 + 4 * w), np.uint8)
    rows[:, 0] = 0  # each row's filter type: none
    rows[:, 1:] = rgba.reshape(h, 4 * w)
    header = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)  # 8 bits, RGBA, not interlaced
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header)
            + _chunk(b"IDAT", zlib.compress(rows.tobytes(), PNG_COMPRESS_LEVEL))
            + _chunk(b"IEND", b""))


def encode(canvas: FigureCanvasAgg) -> str:
    """What the Agg canvas holds, as a base64 PNG data URL."""
    rgba = np.asarray(canvas.buffer_rgba())
    return "data:image/png;base64," + base64.b64encode(png_bytes(rgba)).decode("ascii")


def _pixels(fig: Figure, artist: Artist, renderer) -> tuple[slice, slice]:
    """Buffer rows and columns of the artist's extent, with its edges, inside the figure."""
    w, h = fig.canvas.get_width_height(physical=True)
    box = artist.get_window_extent(renderer)  # display pixels, y up
    x0, x1 = max(int(box.x0) - EDGE_PX, 0), min(int(box.x1) + 1 + EDGE_PX, w)
    r0, r1 = max(h - int(box.y1) - 1 - EDGE_PX, 0), min(h - int(box.y0) + EDGE_PX, h)
    return slice(r0, r1), slice(x0, x1)


class Stamp:
    """An artist (a text label that moves with the data, never changes its
    words) rendered once, alone, on a transparent layer; pasted at a whole
    number of pixels from where it was rendered.

    Agg positions glyphs to 1/64 pixel, so a whole-pixel shift of the layer is
    the same glyphs' raster; the paste blends like Agg's own blender
    (``fixed_blender_rgba_plain``), so it gives the pixels a draw would.
    """

    def __init__(self, fig: Figure, artist: Artist) -> None:
        w, h = fig.canvas.get_width_height(physical=True)
        renderer = RendererAgg(w, h, fig.dpi)  # cleared: transparent
        artist.draw(renderer)
        rows, cols = _pixels(fig, artist, renderer)
        layer = np.asarray(renderer.buffer_rgba())[rows, cols].astype(np.int64)
        self._r0, self._x0 = rows.start, cols.start
        self._rgb, self._alpha = layer[..., :3], layer[..., 3:]

    def paste(self, canvas: FigureCanvasAgg, dx: int, dy: int = 0) -> None:
        """Blend the stamp onto ``canvas``, ``dx`` pixels right and ``dy`` up
        of where it was rendered (clipped at the figure's edges)."""
        buf = np.asarray(canvas.buffer_rgba())
        h, w = buf.shape[:2]
        n_rows, n_cols = self._alpha.shape[:2]
        r0, x0 = self._r0 - dy, self._x0 + dx
        lo_r, hi_r = max(0, -r0), min(n_rows, h - r0)
        lo_c, hi_c = max(0, -x0), min(n_cols, w - x0)
        if lo_r >= hi_r or lo_c >= hi_c:
            return
        dst = buf[r0 + lo_r:r0 + hi_r, x0 + lo_c:x0 + hi_c, :3]
        a = self._alpha[lo_r:hi_r, lo_c:hi_c]
        c = self._rgb[lo_r:hi_r, lo_c:hi_c]
        p = dst.astype(np.int64)
        # Agg on an opaque pixel p with colour c at alpha a, in its integers
        out = ((c * 256 - p * 255) * a + p * 65280) // (a + 65280)
        dst[...] = np.where(a > 0, out, p)

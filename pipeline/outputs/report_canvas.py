"""Figures of the report: matplotlib on Agg canvases (no pyplot), embedded as PNG.

Figures are made at the resolution they are saved at and drawn once each, so
a report of many passes stays quick.
"""

from __future__ import annotations

import base64
import io

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

#: Resolution of the embedded figures (dots per inch); the figures are made at
#: it, so saving them never re-lays out the text for another one.
DPI = 90
#: zlib level of the PNGs: these are small line plots, and zlib's default
#: level costs more time than it saves bytes.
PNG_COMPRESS_LEVEL = 1


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure on its own Agg canvas (no pyplot state to close)."""
    fig = Figure(figsize=figsize, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def png(fig: Figure) -> str:
    """The figure as a base64 PNG data URL: drawn once on its Agg canvas and
    encoded by Pillow straight from the canvas buffer."""
    fig.canvas.draw()
    return encode(fig.canvas)


def encode(canvas: FigureCanvasAgg) -> str:
    """What the Agg canvas holds, as a base64 PNG data URL."""
    w, h = canvas.get_width_height(physical=True)
    image = Image.frombuffer("RGBA", (w, h), canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    buf = io.BytesIO()
    image.save(buf, format="png", compress_level=PNG_COMPRESS_LEVEL)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")

"""The map of a lot in the recording (logs with position).

- ``/map/geo/last``: a GeoPoint per rolled cell at its centre (WGS84),
  coloured by its last ``k1``, light grey when rolled without a ``k1``
  (:data:`.map.cells.NO_K1_RGB`); ground not rolled has no point.
  ``/map/geo/pass``: at the end of each drive, the cells it covered, coloured
  by the ``k1`` it measured there, so the timeline steps through the passes.
- ``/map/top``: a top view in metres from the grid's south-west corner (north
  up): the cells as discs coloured the same way, ``/map/top/legend`` their key
  beside the lot (labelled swatches), and ``/map/top/drum`` the drum's
  footprint (its contact line, ``drum_width_m`` across the facing) and centre
  moving along the track.

The colour scale runs over the 2nd to 98th percentile of the lot's ``k1``;
``/map/caption`` states it, and what the values stand on
(:func:`.map.cells.legend_entries`). :func:`log_cells` draws any map's cells:
the site's recording (``site.rrd``) uses it for the site's map.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
from matplotlib import colormaps

# pyproj loads with the first map logged (``maps.projection`` at the call): a
# log without position does without it
from ... import maps
from ..map.cells import NO_K1_RGB, MapCells, from_lot_map, legend_entries

#: Rerun's 2D views draw y downwards; the top view is drawn north up.
FLIP_Y = np.array([1.0, -1.0])
#: Frames per second of the moving footprint.
FOOTPRINT_RATE_HZ = 5.0
GREY = (*NO_K1_RGB, 255)


def k1_colors(k1: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """RGBA (uint8) of ``k1`` on viridis between ``lo`` and ``hi``; light grey
    (a rolled cell without k1) where NaN."""
    span = hi - lo if hi > lo else 1.0
    rgba = colormaps["viridis"](np.clip((np.nan_to_num(k1, nan=lo) - lo) / span, 0, 1),
                                bytes=True)
    rgba[~np.isfinite(k1)] = GREY
    return rgba


def _scale(k1: np.ndarray) -> tuple[float, float]:
    k1 = k1[np.isfinite(k1)]
    if not k1.size:
        return 0.0, 1.0
    return float(np.percentile(k1, 2)), float(np.percentile(k1, 98))


def _top(cells: MapCells, e: np.ndarray, n: np.ndarray) -> np.ndarray:
    return np.column_stack([e - cells.e0_m, n - cells.n0_m]) * FLIP_Y


def _legend(rec: rr.RecordingStream, cells: MapCells, lo: float, hi: float) -> None:
    """Labelled swatches to the right of the lot, top down: low, middle and high
    k1, and a rolled cell without k1 (ground not rolled has no disc)."""
    top = _top(cells, cells.easting_m, cells.northing_m)
    x = float(top[:, 0].max(initial=0.0)) + 3 * cells.cell_m
    y0 = float(top[:, 1].min(initial=0.0))
    step = max(4 * cells.cell_m, 1.0)
    k1 = np.array([lo, 0.5 * (lo + hi), hi, np.nan])
    labels = [f"k1 {v / 1e6:.1f} MN/m" for v in k1[:3]] + ["rolled, no k1"]
    at = np.column_stack([np.full(4, x), y0 + step * np.arange(4)])
    rec.log("/map/top/legend", rr.Points2D(at, radii=1.5 * cells.cell_m,
                                           colors=k1_colors(k1, lo, hi), labels=labels,
                                           show_labels=False, draw_order=5.0), static=True)
    # the viewer draws a label in its point's colour: dark labels on their own points
    rec.log("/map/top/legend_text", rr.Points2D(
        at + np.array([2.5 * cells.cell_m, 0.0]), radii=0.05 * cells.cell_m,
        colors=[(40, 40, 40)], labels=labels, show_labels=True, draw_order=5.0), static=True)


def log_cells(rec: rr.RecordingStream, cells: MapCells, about: str = "") -> tuple[float, float]:
    """Log the static entities of a map's cells: geographic points, top view,
    legend and caption (``about``: what the map covers, first). Returns the
    colour scale's ends (N/m)."""
    lo, hi = _scale(cells.k1_last_n_per_m)
    lat, lon = maps.projection.to_wgs84(cells.epsg, cells.easting_m, cells.northing_m)
    colors = k1_colors(cells.k1_last_n_per_m, lo, hi)
    rec.log("/map/geo/last", rr.GeoPoints(lat_lon=np.column_stack([lat, lon]),
                                          radii=cells.cell_m / 2, colors=colors), static=True)
    rec.log("/map/top/cells", rr.Points2D(_top(cells, cells.easting_m, cells.northing_m),
                                          radii=0.55 * cells.cell_m, colors=colors,
                                          draw_order=0.0), static=True)
    _legend(rec, cells, lo, hi)
    key = "\n".join(f"- {e}" for e in legend_entries(cells, hatched=False))
    rec.log("/map/caption", rr.TextDocument(
        (f"{about}\n\n" if about else "") +
        f"Last k1 per cell ({cells.cell_m:g} m cells, EPSG:{cells.epsg}); colours viridis "
        f"from {lo / 1e6:.1f} MN/m (dark) to {hi / 1e6:.1f} MN/m (yellow).\n\n{key}",
        media_type=rr.MediaType.MARKDOWN), static=True)
    return lo, hi


def log_map(rec: rr.RecordingStream, lot_map, timeline: str) -> None:
    """Log the map entities of one lot."""
    cells = from_lot_map(lot_map)
    lo, hi = log_cells(rec, cells, "Scrub the timeline: the map view shows each pass's "
                       "cells as the drive ends, the top view (metres, north up) the drum's "
                       "footprint moving.")
    _log_passes(rec, lot_map, timeline, lo, hi)
    _log_footprint(rec, lot_map, cells, timeline)


def _log_passes(rec: rr.RecordingStream, lot_map, timeline: str, lo: float,
                hi: float) -> None:
    cp = lot_map.passes
    g = lot_map.grid
    for k in np.unique(cp.drive):
        at = cp.drive == k
        e, n = g.centres(cp.cell[at])
        lat, lon = maps.projection.to_wgs84(g.epsg, e, n)
        rec.set_time(timeline, duration=float(cp.t_s[at].max()))
        rec.log("/map/geo/pass", rr.GeoPoints(lat_lon=np.column_stack([lat, lon]),
                                              radii=g.cell_m / 2,
                                              colors=k1_colors(cp.k1_n_per_m[at], lo, hi)))


def _log_footprint(rec: rr.RecordingStream, lot_map, cells: MapCells, timeline: str) -> None:
    tr = lot_map.track
    step = max(1, int(round(1.0 / (FOOTPRINT_RATE_HZ * np.median(np.diff(tr.t_s))))))
    i = np.arange(0, tr.t_s.size, step)
    half = lot_map.drum_width_m / 2
    le, ln = -tr.facing_n[i], tr.facing_e[i]  # left of the facing
    e, n = tr.drum_e_m[i], tr.drum_n_m[i]
    a = _top(cells, e + half * le, n + half * ln)
    b = _top(cells, e - half * le, n - half * ln)
    strips = np.stack([a, b], axis=1)
    times = [rr.TimeColumn(timeline, duration=tr.t_s[i])]
    # the style alone is static: static strips or positions would hide the moving ones
    rec.log("/map/top/drum", rr.LineStrips2D.from_fields(colors=[(220, 60, 50)], radii=[0.12],
                                                         draw_order=10.0), static=True)
    rec.send_columns("/map/top/drum", indexes=times,
                     columns=rr.LineStrips2D.columns(strips=list(strips)))
    rec.send_columns("/map/top/drum_centre", indexes=times,
                     columns=rr.Points2D.columns(positions=_top(cells, e, n)))
    rec.log("/map/top/drum_centre", rr.Points2D.from_fields(colors=[(30, 30, 30)], radii=[0.2],
                                                            draw_order=11.0), static=True)

"""One log's map: the GNSS track, the drum's footprint over the cells, the
passes each cell saw and the lot's statistics (:func:`build_lot_map`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely

from ..recording import GnssSeries
from .cells import CellPasses, attribute, last_k1_per_cell, last_per_cell
from .drum_track import DrumTrack, drum_track
from .footprint import Grid, grid_for, sweep
from .projection import to_projected, utm_epsg
from .spots import SpotTests, spot_regression
from .stats import lot_statistics

DEFAULT_CELL_M = 0.5


@dataclass(frozen=True)
class LotMap:
    """One log's map.

    Attributes
    ----------
    grid : Grid
        The cells and the projected CRS (``grid.epsg``).
    track : DrumTrack
    passes : CellPasses
        One entry per cell and coverage.
    cell : ndarray of int
        The mapped cells (covered at least once), increasing.
    easting_m, northing_m : ndarray
        Their centres.
    pass_count : ndarray of int
    last : ndarray of int
        Index into ``passes`` of each cell's last coverage.
    last_k1 : ndarray of int
        Index into ``passes`` of each cell's last coverage with a ``k1``; -1 none.
    stats : dict
        :func:`~.stats.lot_statistics`.
    drum_width_m : float
    notes : list of (str, float or None)
        Warnings with their times (s).
    """

    grid: Grid
    track: DrumTrack
    passes: CellPasses
    cell: np.ndarray
    easting_m: np.ndarray
    northing_m: np.ndarray
    pass_count: np.ndarray
    last: np.ndarray
    last_k1: np.ndarray
    stats: dict
    drum_width_m: float
    notes: list = field(default_factory=list)

    def last_value(self, name: str) -> np.ndarray:
        """A :class:`CellPasses` field at each cell's last coverage with a ``k1``
        (NaN, or empty text, without)."""
        v = getattr(self.passes, name)
        ok = self.last_k1 >= 0
        if v.dtype == object:
            return np.where(ok, v[np.maximum(self.last_k1, 0)], "")
        return np.where(ok, v[np.maximum(self.last_k1, 0)], np.nan)


def build_lot_map(gnss: GnssSeries, machine, windows: Sequence, results: Sequence, *,
                  cell_m: float = DEFAULT_CELL_M, target_k1_n_per_m: float | None = None,
                  target_passes: int | None = None, boundary_en: np.ndarray | None = None,
                  spot_tests: SpotTests | None = None
                  ) -> tuple[LotMap | None, list[tuple[str, float | None]]]:
    """The map of one log from its GNSS fixes and its passes' results.

    Parameters
    ----------
    gnss : GnssSeries
    machine : Machine
        ``antenna_forward_m``, ``antenna_left_m``, ``drum_width_m``.
    windows, results : sequences of PassWindow and PassResult, in pass order.
    cell_m : float
        Cell size (m).
    target_k1_n_per_m, target_passes : optional
        The lot's targets for the statistics.
    boundary_en : ndarray (m, 2), optional
        The lot's outline (easting, northing in the map's UTM zone, m): the
        statistics are then over the cells whose centre lies inside; by
        default over every mapped cell.

    Returns
    -------
    lot_map : LotMap or None
        None (with the reason in the notes) when no map can be made.
    notes : list of (str, float or None)
    """
    if not cell_m > 0:
        raise ValueError(f"cell size {cell_m!r} m must be > 0")
    width = float(getattr(machine, "drum_width_m", np.nan))
    if not width > 0:
        return None, [("the machine has no drum_width_m: no map of the lot (add it to the "
                       "machine file or the 'roller' record)", None)]
    good = gnss.valid & np.isfinite(gnss.latitude_deg) & np.isfinite(gnss.longitude_deg)
    if good.sum() < 3:
        return None, [("fewer than 3 good GNSS fixes: no map of the lot", None)]
    # the zone of the first good fix: every input of a site in one zone shares its grid
    first = int(np.argmax(good))
    epsg = utm_epsg(gnss.latitude_deg[first:first + 1], gnss.longitude_deg[first:first + 1])
    e, n = to_projected(epsg, gnss.latitude_deg[good], gnss.longitude_deg[good])
    track, notes = drum_track(gnss.t_s[good], e, n, gnss.horizontal_std_m[good],
                              float(machine.antenna_forward_m), float(machine.antenna_left_m))
    if track is None:
        return None, notes
    grid = grid_for(track, epsg, cell_m, width)
    cp, more = attribute(sweep(track, grid, width), windows, results)
    notes += more
    if not cp.cell.size:
        return None, notes + [("the drum's footprint covers no cell: no map", None)]
    last = last_per_cell(cp)
    last_k1 = last_k1_per_cell(cp)
    cell = cp.cell[last]
    pass_count = cp.coverage[last]
    k1_last = np.where(last_k1 >= 0, cp.k1_n_per_m[np.maximum(last_k1, 0)], np.nan)
    ce, cn = grid.centres(cell)
    stats = _statistics(cp, cell, ce, cn, pass_count, k1_last, cell_m, target_k1_n_per_m,
                        target_passes, boundary_en)
    stats["crs"] = f"EPSG:{epsg}"
    lot_map = LotMap(grid, track, cp, cell, ce, cn, pass_count, last, last_k1, stats, width,
                     notes)
    if spot_tests is not None:
        stats["spot_tests"] = spot_regression(lot_map, spot_tests)
        left = spot_tests.modulus_pa.size - stats["spot_tests"]["matched"]
        if left:
            notes.append((f"{spot_tests.source}: {left} spot test(s) outside the mapped cells "
                          "or on cells without k1: left out of the regression", None))
    return lot_map, notes


def _statistics(cp: CellPasses, cell, ce, cn, pass_count, k1_last, cell_m, target_k1,
                target_passes, boundary_en) -> dict:
    """:func:`~.stats.lot_statistics` over the cells inside ``boundary_en`` (all
    without one)."""
    inside = np.ones(cell.size, dtype=bool)
    if boundary_en is not None:
        inside = shapely.contains_xy(shapely.Polygon(np.asarray(boundary_en, float)), ce, cn)
    keep = np.isin(cp.cell, cell[inside])
    sub = CellPasses(*(getattr(cp, f)[keep] for f in CellPasses.__dataclass_fields__))
    stats = lot_statistics(pass_count[inside], k1_last[inside], sub, cell_m, target_k1,
                           target_passes)
    stats["within_boundary"] = boundary_en is not None
    return stats

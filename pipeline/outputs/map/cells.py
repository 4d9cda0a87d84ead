"""The cells a map figure or a recording's map tab draws, and what their colours mean.

One shape for both maps: a log's own (:class:`~pipeline.maps.lot_map.LotMap`)
and the site's, rebuilt from its store over every input
(:class:`~pipeline.site.merge.SiteMap`). Three kinds of ground:

- a cell with a ``k1`` (its latest pass with one): coloured by that ``k1``;
- a cell rolled (with the vibrator running) but without a ``k1``: the run-up
  and run-down of a pass, or a pass without a stiffness track point there;
  drawn in :data:`NO_K1_RGB` (hatched in the report);
- ground not rolled: no cell, left empty (white in the report).

:func:`legend_entries` says so in words, with what the values stand on
(the stiffness track's points, or a pass's single ``k1``). Numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Colour of a rolled cell without a k1 (light grey; hatched in the report).
NO_K1_RGB = (200, 200, 200)
#: Hatch of those cells in the report's figure.
NO_K1_HATCH = "////"
#: Row stride of a site cell id (as :data:`pipeline.maps.footprint.SITE_ROW`).
SITE_ROW = 10**8


@dataclass(frozen=True)
class MapCells:
    """The rolled cells of a map, each with its passes and last ``k1``.

    Attributes
    ----------
    col, row : ndarray of int
        Column and row of each cell on its grid (``cell_m`` squares).
    e0_m, n0_m : float
        Easting and northing (m) of the grid's column 0 and row 0 corner.
    cell_m : float
    epsg : int
        The projected CRS (UTM zone) of the easting and northing.
    pass_count : ndarray of int
        Passes with the vibrator running over the cell.
    k1_last_n_per_m : ndarray
        ``k1`` of the cell's latest pass with one (N/m; NaN without).
    k1_source : ndarray of str
        ``track`` (the stiffness track's points), ``pass`` (the pass's single
        ``k1``) or empty (no ``k1``).
    inputs : int
        The logs the cells come from.
    roll_again : ndarray of int
        Indices of the cells in a lot's roll-again areas (site maps with ``--lot``).
    """

    col: np.ndarray
    row: np.ndarray
    e0_m: float
    n0_m: float
    cell_m: float
    epsg: int
    pass_count: np.ndarray
    k1_last_n_per_m: np.ndarray
    k1_source: np.ndarray
    inputs: int = 1
    roll_again: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def easting_m(self) -> np.ndarray:
        return self.e0_m + (self.col + 0.5) * self.cell_m

    @property
    def northing_m(self) -> np.ndarray:
        return self.n0_m + (self.row + 0.5) * self.cell_m

    @property
    def has_k1(self) -> np.ndarray:
        return np.isfinite(self.k1_last_n_per_m)


def from_lot_map(lot_map) -> MapCells:
    """The cells of one log's map."""
    g = lot_map.grid
    return MapCells(lot_map.cell % g.nx, lot_map.cell // g.nx, g.e0_m, g.n0_m, g.cell_m,
                    g.epsg, np.asarray(lot_map.pass_count, np.int64),
                    lot_map.last_value("k1_n_per_m"),
                    np.asarray(lot_map.last_value("k1_source"), dtype=object))


def _floats(values) -> np.ndarray:
    return np.asarray([np.nan if v is None else v for v in values], float)


def from_site(cells: dict, epsg: int, cell_m: float, inputs: int,
              roll_again_ids=()) -> MapCells:
    """The cells of the site's map (:class:`~pipeline.site.merge.SiteMap` ``cells``);
    ``roll_again_ids``: site cell ids in a roll-again area."""
    ids = np.asarray(cells["cell_id"], np.int64)
    row, col = ids // SITE_ROW, ids % SITE_ROW
    r0 = int(row.min()) if ids.size else 0
    c0 = int(col.min()) if ids.size else 0
    again = np.flatnonzero(np.isin(ids, np.asarray(list(roll_again_ids), np.int64)))
    source = np.asarray([str(s or "") for s in cells["k1_last_source"]], dtype=object)
    return MapCells(col - c0, row - r0, c0 * cell_m, r0 * cell_m, float(cell_m), int(epsg),
                    np.asarray(cells["pass_count"], np.int64),
                    _floats(cells["k1_last_n_per_m"]), source, int(inputs), again)


def _cells(n: int) -> str:
    return f"{n} cell" + ("" if n == 1 else "s")


def k1_stands_on(cells: MapCells) -> str:
    """What the cells' k1 values stand on, in words."""
    track = int(np.sum(cells.k1_source == "track"))
    single = int(np.sum(cells.k1_source == "pass"))
    text = (f"k1 of each cell's latest pass with a k1: read from that pass's stiffness "
            f"track where the drum passed the cell ({_cells(track)})")
    if single:
        text += f", or the pass's single k1 where it has no track ({_cells(single)})"
    return text


def legend_entries(cells: MapCells, hatched: bool = True) -> list[str]:
    """The legend of a map of ``cells``: the kinds of ground and what the values
    stand on (the report's figure and the recording's map tab say the same;
    ``hatched``: the report's figure hatches the cells without k1)."""
    n_k1 = int(cells.has_k1.sum())
    n_none = int((~cells.has_k1).sum())
    out = [f"coloured: {k1_stands_on(cells)}" if n_k1 else "no cell has a k1",
           f"grey{', hatched' if hatched else ''}: rolled, no k1 ({_cells(n_none)}: a pass's run-up or run-down, "
           "or no stiffness-track point there)",
           "white: not rolled" if hatched else "no disc: not rolled",
           "passes: drives over the cell with the vibrator running"]
    if cells.inputs > 1:
        out.append(f"over {cells.inputs} logs of the site, every day and machine")
    return out


def raster(cells: MapCells, values: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """Cell values on the grid (NaN where not rolled), and the extent in metres
    from the grid's south-west corner ``[x0, x1, y0, y1]``."""
    if not cells.col.size:
        return np.full((1, 1), np.nan), [0.0, cells.cell_m, 0.0, cells.cell_m]
    c0, c1 = int(cells.col.min()), int(cells.col.max()) + 1
    r0, r1 = int(cells.row.min()), int(cells.row.max()) + 1
    img = np.full((r1 - r0, c1 - c0), np.nan)
    img[cells.row - r0, cells.col - c0] = values
    m = cells.cell_m
    return img, [c0 * m, c1 * m, r0 * m, r1 * m]

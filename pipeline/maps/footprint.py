"""The drum's footprint swept along its track, onto a grid of square cells.

The footprint is the drum's contact line: ``drum_width_m`` wide, across the
facing, centred on the drum centre. A drive covers a cell when the cell's
centre lies within half the drum width of the drum centre's path, measured
across the facing at the path point nearest the cell, and, where that point
is one of the path's ends, not beyond it. The path is densified to a quarter
cell (or 0.1 m) first. The drum passed the cell at the station of the nearest
point plus the cell's offset along the facing (the nearest point itself is
ill-defined along the path a drum's half-width away, where centimetres of
GNSS noise across the path outweigh decimetres along it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .drum_track import DrumTrack

#: Row stride of a site cell id: more columns than any UTM zone has at 0.01 m.
SITE_ROW = 10**8
#: Densified path spacing, as a fraction of the cell size (and at most 0.1 m).
SPACING_CELLS = 0.25


@dataclass(frozen=True)
class Grid:
    """Square cells aligned to multiples of ``cell_m`` in the projected CRS.

    Cell ``i`` has column ``i % nx``, row ``i // nx``, and its centre at
    ``(e0_m + (col + 0.5) cell_m, n0_m + (row + 0.5) cell_m)``. ``e0_m`` and
    ``n0_m`` are whole multiples of ``cell_m``, so the grid is a window on the
    site's grid, whose cell ids (:meth:`site_ids`) are the same in every input.
    """

    epsg: int
    cell_m: float
    e0_m: float
    n0_m: float
    nx: int
    ny: int

    def site_ids(self, cells: np.ndarray) -> np.ndarray:
        """The cells' ids on the site grid: ``row * SITE_ROW + column``, column
        and row counted from easting and northing 0 (``floor(e / cell_m)``)."""
        cells = np.asarray(cells, dtype=np.int64)
        col0 = int(round(self.e0_m / self.cell_m))
        row0 = int(round(self.n0_m / self.cell_m))
        return (cells // self.nx + row0) * SITE_ROW + (cells % self.nx + col0)

    def centres(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Easting and northing (m) of the cells' centres."""
        cells = np.asarray(cells, dtype=np.int64)
        return (self.e0_m + (cells % self.nx + 0.5) * self.cell_m,
                self.n0_m + (cells // self.nx + 0.5) * self.cell_m)


@dataclass(frozen=True)
class Hits:
    """Each time the drum covered a cell: one entry per (cell, drive).

    ``t_s`` is when the drum centre passed the cell (s from time zero),
    ``std_m`` the horizontal 1-sigma of the fixes there (m).
    """

    cell: np.ndarray
    drive: np.ndarray
    t_s: np.ndarray
    std_m: np.ndarray


def grid_for(track: DrumTrack, epsg: int, cell_m: float, drum_width_m: float) -> Grid:
    """The grid covering the track with half a drum and a cell to spare."""
    pad = 0.5 * drum_width_m + cell_m
    moving = track.drive >= 0
    e, n = track.drum_e_m[moving], track.drum_n_m[moving]
    e0 = np.floor((e.min() - pad) / cell_m) * cell_m
    n0 = np.floor((n.min() - pad) / cell_m) * cell_m
    nx = int(np.ceil((e.max() + pad - e0) / cell_m))
    ny = int(np.ceil((n.max() + pad - n0) / cell_m))
    return Grid(int(epsg), float(cell_m), float(e0), float(n0), nx, ny)


def _dense(track: DrumTrack, idx: np.ndarray, step_m: float):
    """Path of one drive densified to ``step_m``: (e, n, fe, fn, t, std, spacing)."""
    e, n = track.drum_e_m[idx], track.drum_n_m[idx]
    ds = np.hypot(np.diff(e), np.diff(n))
    s = np.concatenate(([0.0], np.cumsum(ds)))
    m = max(2, int(np.ceil(s[-1] / step_m)) + 1)
    q = np.linspace(0.0, s[-1], m)
    if s[-1] <= 0:
        q = np.zeros(1)
    keep = np.concatenate(([True], ds > 0))  # interp needs increasing stations
    sk = s[keep]

    def at(v: np.ndarray) -> np.ndarray:
        return np.interp(q, sk, v[idx][keep])

    fe, fn = at(track.facing_e), at(track.facing_n)
    norm = np.hypot(fe, fn)
    norm[norm == 0] = 1.0
    spacing = q[1] - q[0] if q.size > 1 else step_m
    return at(track.drum_e_m), at(track.drum_n_m), fe / norm, fn / norm, at(track.t_s), \
        at(track.std_m), spacing, q


def sweep(track: DrumTrack, grid: Grid, drum_width_m: float) -> Hits:
    """Every (cell, drive) the footprint covered, in drive order."""
    half = 0.5 * drum_width_m
    step = min(SPACING_CELLS * grid.cell_m, 0.1)
    out: list[tuple[np.ndarray, ...]] = []
    for k in range(int(track.drive.max()) + 1):
        idx = np.flatnonzero(track.drive == k)
        if idx.size < 2:
            continue
        e, n, fe, fn, t, std, spacing, q = _dense(track, idx, step)
        sense = float(track.sense[idx[0]])
        reach = half + spacing + grid.cell_m
        c0 = max(int(np.floor((e.min() - reach - grid.e0_m) / grid.cell_m)), 0)
        c1 = min(int(np.ceil((e.max() + reach - grid.e0_m) / grid.cell_m)), grid.nx)
        r0 = max(int(np.floor((n.min() - reach - grid.n0_m) / grid.cell_m)), 0)
        r1 = min(int(np.ceil((n.max() + reach - grid.n0_m) / grid.cell_m)), grid.ny)
        cols, rows = np.meshgrid(np.arange(c0, c1), np.arange(r0, r1))
        cells = (rows * grid.nx + cols).ravel()
        ce, cn = grid.centres(cells)
        dist, j = cKDTree(np.column_stack([e, n])).query(np.column_stack([ce, cn]),
                                                         distance_upper_bound=reach)
        near = np.isfinite(dist)
        cells, ce, cn, j = cells[near], ce[near], cn[near], j[near]
        de, dn = ce - e[j], cn - n[j]
        along = de * fe[j] + dn * fn[j]
        across = -de * fn[j] + dn * fe[j]
        # along the travel: beyond the last point or before the first is not swept
        travel = along * sense
        ends = ((j == 0) & (travel < -spacing)) | ((j == e.size - 1) & (travel > spacing))
        cover = (np.abs(across) <= half) & ~ends
        t_cell = np.interp(q[j] + travel, q, t)
        out.append((cells[cover], np.full(int(cover.sum()), k), t_cell[cover], std[j][cover]))
    if not out:
        z = np.zeros(0)
        return Hits(z.astype(np.int64), z.astype(np.int64), z, z)
    cell, drive, t_s, std_m = (np.concatenate([o[i] for o in out]) for i in range(4))
    return Hits(cell.astype(np.int64), drive.astype(np.int64), t_s, std_m)

"""The soil of a simulated lot and the map truth.

``k1`` at a point after its ``j``-th coverage by the drum follows a
compaction law that reaches a plateau::

    k1_j(x) = k_inf(x) - (k_inf(x) - k_0(x)) * rate**(j - 1),   k_0 = first_ratio * k_inf

``log k_inf`` is a spatial random field: a sum of random Fourier modes whose
correlation lengths are log-uniform in ``correlation_m`` (1-10 m), of log
standard deviation ``field_sd``, minus Gaussian soft spots; it tapers to the
plateau's mean over the lot's first and last metre, so that the approaches,
where the vibrator runs up and down, are alike at both ends. ``j`` counts the
vibrating coverages (a static pass, such as a lane change with the vibration
off, compacts little and is not counted). The drum measures the mean over its
width: the point values across the footprint, each at its own coverage count
(the lane overlaps see more passes), averaged. That drum value, at the instant
the drum centre passes a cell, is the truth of the cell's ``k1`` for that pass
("the stiffness under the footprint").

Swept areas are shapely polygons (the union of the footprint's quadrilaterals
between path stations), so the truth's pass counts do not share code with the
map stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from .lot import Drive, LotSpec, to_projected

#: Points across the drum's width where the soil is sampled.
ACROSS_POINTS = 15
#: Station spacing of the drum's k1 along a drive (m).
K1_STATION_M = 0.1


@dataclass(frozen=True)
class SoilSpec:
    """The lot's soil (see the module notes)."""

    k1_plateau_n_per_m: float = 5.0e7
    first_ratio: float = 0.45
    rate: float = 0.5
    field_sd: float = 0.15
    correlation_m: tuple[float, float] = (1.0, 10.0)
    modes: int = 48
    soft_spots: int = 3
    soft_depth: float = 0.45
    soft_radius_m: float = 1.5


@dataclass(frozen=True)
class Field:
    """Drawn field: mode wave vectors (rad/m), phases, amplitude, soft spots (x, y)."""

    kx: np.ndarray
    ky: np.ndarray
    phase: np.ndarray
    amp: float
    spots: np.ndarray
    soil: SoilSpec
    lot_length_m: float

    def k_inf(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Plateau stiffness (N/m) at lot coordinates."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        g = self.amp * np.cos(np.multiply.outer(x, self.kx) + np.multiply.outer(y, self.ky)
                              + self.phase).sum(axis=-1)
        for sx, sy in self.spots:
            r2 = (x - sx) ** 2 + (y - sy) ** 2
            g = g - self.soil.soft_depth * np.exp(-r2 / (2 * self.soil.soft_radius_m ** 2))
        u = np.clip(np.minimum(x, self.lot_length_m - x), 0.0, 1.0)
        return self.soil.k1_plateau_n_per_m * np.exp(g * u * u * (3 - 2 * u))

    def k1(self, x: np.ndarray, y: np.ndarray, coverage: np.ndarray) -> np.ndarray:
        """``k1`` (N/m) of points at their ``coverage``-th pass (1 = the first)."""
        ki = self.k_inf(x, y)
        s = self.soil
        return ki - (ki - s.first_ratio * ki) * s.rate ** (np.asarray(coverage) - 1)


def draw_field(soil: SoilSpec, spec: LotSpec, rng: np.random.Generator) -> Field:
    ell = np.exp(rng.uniform(*np.log(soil.correlation_m), soil.modes))
    ang = rng.uniform(0, 2 * np.pi, soil.modes)
    k = 1.0 / ell
    width = spec.lanes * (spec.drum_width_m - spec.overlap_m)
    spots = np.column_stack([rng.uniform(0.15, 0.85, soil.soft_spots) * spec.lane_length_m,
                             rng.uniform(0.1, 0.9, soil.soft_spots) * width])
    return Field(k * np.cos(ang), k * np.sin(ang), rng.uniform(0, 2 * np.pi, soil.modes),
                 soil.field_sd * np.sqrt(2.0 / soil.modes), spots, soil, spec.lane_length_m)


def swept_polygon(spec: LotSpec, d: Drive, from_m: float = 0.0,
                  to_m: float = np.inf) -> shapely.Geometry:
    """The drive's swept area in the projected CRS (union of footprint quads),
    between stations ``from_m`` and ``to_m``."""
    e, n = to_projected(spec, d.x_m, d.y_m)
    fe, fn = np.gradient(e) * d.sense, np.gradient(n) * d.sense
    norm = np.hypot(fe, fn)
    le, ln = -fn / norm, fe / norm  # left of the facing
    h = spec.drum_width_m / 2
    left = np.column_stack([e + h * le, n + h * ln])
    right = np.column_stack([e - h * le, n - h * ln])
    quads = [shapely.Polygon([left[i], left[i + 1], right[i + 1], right[i]])
             for i in range(e.size - 1) if d.s_m[i + 1] > from_m and d.s_m[i] < to_m]
    # on a tight curve the inner side folds back: a quad may cross itself
    return shapely.union_all(shapely.make_valid(np.array(quads, dtype=object)))


def drum_k1(spec: LotSpec, field: Field, drives: list[Drive], polys: list) -> list[tuple]:
    """Per drive ``(stations_m, k1_n_per_m)``: the drum's value along its path
    (``polys``: the drives' vibrating swept areas)."""
    out = []
    h = spec.drum_width_m / 2
    for m, d in enumerate(drives):
        s = np.arange(0.0, d.s_m[-1] + K1_STATION_M / 2, K1_STATION_M)
        x, y = np.interp(s, d.s_m, d.x_m), np.interp(s, d.s_m, d.y_m)
        gx, gy = np.interp(s, d.s_m, np.gradient(d.x_m)), np.interp(s, d.s_m, np.gradient(d.y_m))
        norm = np.hypot(gx, gy)
        lx, ly = -gy / norm, gx / norm
        u = np.linspace(-h, h, ACROSS_POINTS)
        px, py = x[:, None] + u * lx[:, None], y[:, None] + u * ly[:, None]
        pe, pn = to_projected(spec, px, py)
        cov = np.ones(px.shape)
        for poly in polys[:m]:
            cov += shapely.contains_xy(poly, pe, pn)
        out.append((s, field.k1(px, py, cov).mean(axis=1)))
    return out


def truth_cells(spec: LotSpec, drives: list[Drive], polys: list, vib_polys: list,
                k1_along: list, easting_m: np.ndarray,
                northing_m: np.ndarray) -> dict[str, np.ndarray]:
    """The truth at cell centres: pass count (every drive), and per drive the
    drum's ``k1`` when it passed the cell vibrating (NaN elsewhere)."""
    pts = shapely.points(easting_m, northing_m)
    count = np.zeros(easting_m.size, dtype=np.int64)
    k1 = np.full((len(drives), easting_m.size), np.nan)
    for m, (d, poly, (s, k)) in enumerate(zip(drives, polys, k1_along, strict=True)):
        count += shapely.contains_xy(poly, easting_m, northing_m)
        inside = shapely.contains_xy(vib_polys[m], easting_m, northing_m)
        e, n = to_projected(spec, d.x_m, d.y_m)
        line = shapely.LineString(np.column_stack([e, n]))
        st = shapely.line_locate_point(line, pts[inside])
        k1[m, inside] = np.interp(st, s, k)
    return {"pass_count": count, "k1_per_drive": k1}


def edge_distance(polys: list, easting_m: np.ndarray, northing_m: np.ndarray) -> np.ndarray:
    """Distance (m) of each point from the nearest footprint edge of any drive."""
    pts = shapely.points(easting_m, northing_m)
    dist = np.full(easting_m.size, np.inf)
    for poly in polys:
        dist = np.minimum(dist, shapely.distance(shapely.boundary(poly), pts))
    return dist


#: Modulus of a spot test per ``k1`` of the soil at its point (Pa per N/m): a
#: proportional stand-in for the layered soil under the plate, whose scatter
#: is ``SPOT_SCATTER`` (log SD).
SPOT_FACTOR = {"plate": 4.0, "LWD": 3.0}
SPOT_SCATTER = 0.08


def spot_tests(spec: LotSpec, field: Field, vib_polys: list, rng: np.random.Generator,
               per_type: int = 10) -> dict[str, np.ndarray]:
    """Spot tests at random points of the lot proper after the last pass.

    Each point's ``k1`` is the soil's after its vibrating coverages (what the
    last pass over it measured); the modulus is ``SPOT_FACTOR[type]`` times it,
    with a log-normal scatter of ``SPOT_SCATTER``.
    """
    width = (spec.drum_width_m - spec.overlap_m) * (spec.lanes - 1) + spec.drum_width_m
    kinds = np.repeat(np.array(list(SPOT_FACTOR), dtype=object), per_type)
    x = rng.uniform(1.0, spec.lane_length_m - 1.0, kinds.size)
    y = rng.uniform(0.5, width - 0.5, kinds.size)
    e, n = to_projected(spec, x, y)
    cov = np.zeros(kinds.size)
    for poly in vib_polys:
        cov += shapely.contains_xy(poly, e, n)
    k1 = field.k1(x, y, np.maximum(cov, 1))
    factor = np.array([SPOT_FACTOR[k] for k in kinds])
    modulus = factor * k1 * np.exp(rng.normal(0.0, SPOT_SCATTER, kinds.size))
    return {"easting_m": e, "northing_m": n, "test_type": kinds, "k1_point_n_per_m": k1,
            "modulus_pa": modulus}

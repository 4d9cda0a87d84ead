"""A simulated lot: lanes driven back and forth, GNSS fixes, soil under the drum.

Geometry in lot coordinates ``(x, y)`` (m): lanes along ``x`` from ``0`` to
``lane_length_m``, lane ``i`` centred at ``y = W/2 + i (W - overlap)``. Each
drive (a traversal) runs the whole lane plus an approach of ``approach_m``
beyond both ends, where the vibrator runs up and down; a drive into a new lane
changes lanes by a smooth S-curve over the first ``lane_change_m`` of its
approach. The vibrator runs only between ``lane_change_m`` from either end of a
drive, so every pass's run-up and run-down lie on ground that every vibrating
pass of its lane covers. The roller never
turns: it drives forward along ``+x`` and reverses along ``-x``, its facing
``+x`` (along the path's tangent) throughout, so every other drive is a
reverse pass. Between drives it stands still for ``idle_s``.

Travel speed per drive drawn in ``speed_range_m_s``, reached and left by
raised-cosine ramps of ``ramp_s``. The lot axes are rotated to ``bearing_deg``
(clockwise from north) and placed at ``origin_e_m, origin_n_m`` in ``epsg``.

GNSS: the antenna lies ``antenna_forward_m`` behind and ``antenna_left_m``
right of the drum centre; fixes at ``fix_rate_hz`` with white RTK noise of
``rtk_std_m``, plus episodes of float fixes (an offset wandering up to
``float_error_m``, reported 1-sigma ``float_std_m``) and of lost fixes (no
position). The soil and the truth are in :mod:`.lot_soil`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..maps.projection import to_wgs84
from ..recording import GnssSeries

#: Spacing of the stations along a drive's path (m).
STATION_M = 0.05


@dataclass(frozen=True)
class LotSpec:
    """The lot, the roller's plan and the GNSS receiver (see the module notes)."""

    lanes: int = 6
    lane_length_m: float = 50.0
    drum_width_m: float = 2.1
    overlap_m: float = 0.1
    passes_per_lane: int = 4
    approach_m: float = 8.0
    lane_change_m: float = 6.0
    speed_range_m_s: tuple[float, float] = (2.0 / 3.6, 6.0 / 3.6)
    ramp_s: float = 2.0
    idle_s: float = 3.0
    bearing_deg: float = 30.0
    epsg: int = 32632
    origin_e_m: float = 691_500.0
    origin_n_m: float = 5_334_700.0
    antenna_forward_m: float = 2.2
    antenna_left_m: float = 0.4
    fix_rate_hz: float = 10.0
    rtk_std_m: float = 0.02
    float_episodes: int = 2
    float_s: float = 6.0
    float_error_m: float = 0.5
    float_std_m: float = 0.4
    lost_episodes: int = 2
    lost_s: float = 3.0


@dataclass(frozen=True)
class Drive:
    """One traversal: its path, stations and timing.

    ``x_m, y_m`` are lot coordinates along the path at stations ``s_m`` (m,
    in travel order); ``t0_s, t1_s`` the start and end of motion (s from the
    recording's first sample); ``speed_m_s`` the cruise speed; ``sense`` +1
    forward, -1 reverse; ``lane`` its lane; ``vibration_from_m``,
    ``vibration_to_m`` the stations where the vibrator starts and stops.
    """

    lane: int
    sense: int
    x_m: np.ndarray
    y_m: np.ndarray
    s_m: np.ndarray
    t0_s: float
    t1_s: float
    speed_m_s: float
    vibration_from_m: float = 0.0
    vibration_to_m: float = np.inf

    @property
    def vibration_start_s(self) -> float:
        """When the vibrator starts (s)."""
        return float(self.time_at(np.array([self.vibration_from_m]))[0])

    @property
    def vibration_end_s(self) -> float:
        """When the vibrator stops (s)."""
        return float(self.time_at(np.array([min(self.vibration_to_m, self.s_m[-1])]))[0])

    def station_at(self, t_s: np.ndarray) -> np.ndarray:
        """Distance travelled (m) at times ``t_s`` (raised-cosine ramps at both ends)."""
        return _station(np.asarray(t_s, float) - self.t0_s, self.t1_s - self.t0_s,
                        self.speed_m_s, self.s_m[-1])

    def time_at(self, s_m: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`station_at` (s)."""
        tt = np.linspace(self.t0_s, self.t1_s, 4001)
        return np.interp(s_m, self.station_at(tt), tt)


def _station(t: np.ndarray, duration: float, v: float, length: float) -> np.ndarray:
    """Distance after ``t`` s of a drive of ``duration`` s over ``length`` m at
    cruise speed ``v``, with raised-cosine ramps of ``r = duration - length / v``
    at both ends (each ramp covers ``v r / 2``)."""
    r = duration - length / v
    t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, duration)
    if r <= 0:
        return v * t
    out = v * (t - r / 2)
    up = t < r
    out[up] = v * (t[up] / 2 - r / (2 * np.pi) * np.sin(np.pi * t[up] / r))
    dn = t > duration - r
    td = t[dn] - (duration - r)
    out[dn] = v * (duration - 1.5 * r) + v * (td / 2 + r / (2 * np.pi) * np.sin(np.pi * td / r))
    return out


def lane_y(spec: LotSpec, lane: int) -> float:
    return spec.drum_width_m / 2 + lane * (spec.drum_width_m - spec.overlap_m)


def plan(spec: LotSpec, rng: np.random.Generator) -> list[Drive]:
    """The drives of the lot, in time order, laid from t = idle_s."""
    a, length = spec.approach_m, spec.lane_length_m
    drives = []
    t = 0.0
    y_prev = lane_y(spec, 0)
    for lane in range(spec.lanes):
        y = lane_y(spec, lane)
        for k in range(spec.passes_per_lane):
            sense = 1 if len(drives) % 2 == 0 else -1
            x = np.arange(-a, length + a + STATION_M / 2, STATION_M)
            x = x if sense > 0 else x[::-1]
            u = np.clip(np.abs(x - x[0]) / spec.lane_change_m, 0.0, 1.0)
            yy = y_prev + (y - y_prev) * u * u * (3 - 2 * u) if k == 0 else np.full(x.size, y)
            s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(yy)))))
            v = float(rng.uniform(*spec.speed_range_m_s))
            t0 = t + spec.idle_s
            t1 = t0 + s[-1] / v + spec.ramp_s
            off = spec.lane_change_m
            drives.append(Drive(lane, sense, x, yy, s, t0, t1, v, off, s[-1] - off))
            t = t1
            y_prev = y
    return drives


def to_projected(spec: LotSpec, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lot coordinates to easting and northing (m) in ``spec.epsg``."""
    b = np.deg2rad(spec.bearing_deg)
    return (spec.origin_e_m + x * np.sin(b) - y * np.cos(b),
            spec.origin_n_m + x * np.cos(b) + y * np.sin(b))


def to_lot(spec: LotSpec, easting_m: np.ndarray,
           northing_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Projected positions to lot coordinates (m)."""
    b = np.deg2rad(spec.bearing_deg)
    de, dn = np.asarray(easting_m) - spec.origin_e_m, np.asarray(northing_m) - spec.origin_n_m
    return de * np.sin(b) + dn * np.cos(b), -de * np.cos(b) + dn * np.sin(b)


def lot_outline(spec: LotSpec) -> np.ndarray:
    """The lot proper (lanes from x = 0 to the lane length), corners (e, n) in the CRS."""
    width = lane_y(spec, spec.lanes - 1) + spec.drum_width_m / 2
    x = np.array([0.0, spec.lane_length_m, spec.lane_length_m, 0.0])
    y = np.array([0.0, 0.0, width, width])
    return np.column_stack(to_projected(spec, x, y))


def drum_pose(spec: LotSpec, drives: list[Drive], t_s: np.ndarray):
    """Drum centre (lot coordinates) and facing unit vector at times ``t_s``,
    standing still between drives and after the last."""
    t_s = np.asarray(t_s, float)
    x, y = np.full(t_s.size, drives[0].x_m[0]), np.full(t_s.size, drives[0].y_m[0])
    fx, fy = np.ones(t_s.size), np.zeros(t_s.size)
    for d in drives:
        at = t_s >= d.t0_s
        s = d.station_at(t_s[at])
        x[at], y[at] = np.interp(s, d.s_m, d.x_m), np.interp(s, d.s_m, d.y_m)
        gx, gy = np.gradient(d.x_m) * d.sense, np.gradient(d.y_m) * d.sense
        norm = np.hypot(gx, gy)
        fx[at], fy[at] = np.interp(s, d.s_m, gx / norm), np.interp(s, d.s_m, gy / norm)
    return x, y, fx, fy


def _episodes(rng: np.random.Generator, count: int, length_s: float, t_end_s: float,
              t_s: np.ndarray) -> list[np.ndarray]:
    starts = np.sort(rng.uniform(0.1 * t_end_s, 0.9 * t_end_s, count))
    return [(t_s >= a) & (t_s < a + length_s) for a in starts]


def gnss_fixes(spec: LotSpec, drives: list[Drive], duration_s: float,
               rng: np.random.Generator) -> tuple[GnssSeries, dict]:
    """The antenna's fixes over the log, and what was done to them."""
    t = np.arange(0.0, duration_s, 1.0 / spec.fix_rate_hz)
    x, y, fx, fy = drum_pose(spec, drives, t)
    ax = x - spec.antenna_forward_m * fx + spec.antenna_left_m * fy
    ay = y - spec.antenna_forward_m * fy - spec.antenna_left_m * fx
    e, n = to_projected(spec, ax, ay)
    e = e + rng.normal(0.0, spec.rtk_std_m, t.size)
    n = n + rng.normal(0.0, spec.rtk_std_m, t.size)
    std = np.full(t.size, spec.rtk_std_m)
    valid = np.ones(t.size, dtype=bool)
    floats = _episodes(rng, spec.float_episodes, spec.float_s, duration_s, t)
    for m in floats:
        k = int(m.sum())
        wander = np.cumsum(rng.normal(0.0, 1.0, (2, k)), axis=1)
        wander *= spec.float_error_m / max(float(np.abs(wander).max()), 1e-9)
        e[m] += wander[0]
        n[m] += wander[1]
        std[m], valid[m] = spec.float_std_m, False
    lat, lon = to_wgs84(spec.epsg, e, n)
    losts = _episodes(rng, spec.lost_episodes, spec.lost_s, duration_s, t)
    for m in losts:
        lat[m], lon[m], std[m], valid[m] = np.nan, np.nan, np.nan, False
    alt = np.full(t.size, 520.0) + rng.normal(0.0, 2 * spec.rtk_std_m, t.size)
    info = {"float_episodes_s": [[float(t[m][0]), float(t[m][-1])] for m in floats if m.any()],
            "lost_episodes_s": [[float(t[m][0]), float(t[m][-1])] for m in losts if m.any()]}
    return GnssSeries(t, lat, lon, alt, std, valid), info

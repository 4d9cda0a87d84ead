"""Simulate a lot's log: the drives, the vibration passes on them, the fixes.

:func:`simulate_lot` plans the drives (:mod:`.lot`), draws the soil
(:mod:`.lot_soil`) and, with ``dynamics``, runs the roller simulator
(:func:`~.run.simulate_run`) with one pass per drive: the vibrator runs up as
the drive sets off and down as it stops, and the soil under the drum varies
along the pass through ``PassSpec.k1_factor``. The recording gets the
antenna's GNSS fixes; the truth gets, on top of the simulator's, the map truth
(each drive's path and its drum ``k1`` along it, and per cell of a grid the
pass count and the ``k1`` per pass).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..maps.projection import to_wgs84
from ..model import Machine
from ..recording import Recording
from .lot import Drive, LotSpec, gnss_fixes, plan, to_projected
from .lot_soil import Field, SoilSpec, draw_field, drum_k1, swept_polygon, truth_cells
from .profiles import PassSpec
from .run import simulate_run
from .sensors import SensorSpec

#: Longest vibrator run-up and run-down at a drive's ends (s).
RAMP_MAX_S = 3.0
#: How far into its vibrating part a pass's reference k1 is taken (m).
REF_IN_M = 1.0


@dataclass(frozen=True)
class Lot:
    """A simulated lot: its plan, soil and truth along each drive."""

    spec: LotSpec
    drives: list[Drive]
    field: Field
    polygons: list  # per drive, its swept area
    vib_polygons: list  # per drive, the area it swept vibrating
    k1_along: list  # per drive (stations_m, k1_n_per_m)

    def drum_k1_at(self, m: int, t_s: np.ndarray) -> np.ndarray:
        """Drum ``k1`` (N/m) of drive ``m`` at times ``t_s``."""
        s, k = self.k1_along[m]
        return np.interp(self.drives[m].station_at(t_s), s, k)

    def truth_cells(self, easting_m: np.ndarray, northing_m: np.ndarray) -> dict:
        return truth_cells(self.spec, self.drives, self.polygons, self.vib_polygons,
                           self.k1_along, easting_m, northing_m)


def build_lot(spec: LotSpec, soil: SoilSpec, rng: np.random.Generator) -> Lot:
    drives = plan(spec, rng)
    field = draw_field(soil, spec, rng)
    polys = [swept_polygon(spec, d) for d in drives]
    vib = [swept_polygon(spec, d, d.vibration_from_m, d.vibration_to_m) for d in drives]
    return Lot(spec, drives, field, polys, vib, drum_k1(spec, field, drives, vib))


def pass_specs(lot: Lot, omega_op_rad_s: float, zeta: float) -> list[PassSpec]:
    """One vibration pass per drive, between its vibration stations: run-up as
    the drum passes the first, run-down ending at the second."""
    out = []
    prev_end = 0.0
    for m, d in enumerate(lot.drives):
        t_on, t_off = d.vibration_start_s, d.vibration_end_s
        duration = t_off - t_on
        ramp = min(RAMP_MAX_S, duration / 4)
        # the pass's k1 is the soil where it runs up, a metre in (the approaches are
        # alike at both ends, so the sweeps see it); k1_factor carries the lot's field
        s, k = lot.k1_along[m]
        ref = float(np.interp(d.vibration_from_m + REF_IN_M, s, k))

        def factor(t, _m=m, _t_on=t_on, _ref=ref):
            return lot.drum_k1_at(_m, _t_on + np.asarray(t, float)) / _ref

        out.append(PassSpec(ref, zeta, omega_op_rad_s, idle_before_s=t_on - prev_end,
                            run_up_s=ramp, steady_s=duration - 2 * ramp, run_down_s=ramp,
                            k1_factor=factor, travel_speed_m_s=d.speed_m_s))
        prev_end = t_off
    return out


def lot_machine(base: Machine, spec: LotSpec, drum_radius_m: float = 0.75) -> Machine:
    return dataclasses.replace(base, antenna_forward_m=spec.antenna_forward_m,
                               antenna_left_m=spec.antenna_left_m,
                               drum_width_m=spec.drum_width_m, drum_radius_m=drum_radius_m)


def simulate_lot(machine: Machine, spec: LotSpec, soil: SoilSpec, sensors: SensorSpec,
                 seed: int, t0_ns: int, *, omega_op_rad_s: float = 264.0, zeta: float = 0.15,
                 cell_m: float = 0.5, source: str = "") -> tuple[Recording, dict, Lot]:
    """The lot's log (vibration and GNSS) with its truth.

    Parameters
    ----------
    machine : Machine
        Given the lot's antenna offsets and drum width (:func:`lot_machine`).
    spec, soil : LotSpec, SoilSpec
    sensors : SensorSpec
    seed : int
        One generator draws the plan, the soil, the fixes, then the dynamics.
    t0_ns : int
        Epoch time of the first sample (ns).
    cell_m : float
        Cell size of the truth grid (m), aligned to multiples of it in the CRS.

    Returns
    -------
    recording, truth, lot
    """
    rng = np.random.Generator(np.random.PCG64(seed))
    lot = build_lot(spec, soil, rng)
    passes = pass_specs(lot, omega_op_rad_s, zeta)
    duration = lot.drives[-1].t1_s + 2.0
    gnss, gnss_info = gnss_fixes(spec, lot.drives, duration, rng)
    # the log runs on until the roller has stopped after its last pass, and 2 s more
    tail = duration - lot.drives[-1].vibration_end_s
    rec, truth = simulate_run(machine, passes, sensors, int(rng.integers(2**31)), t0_ns,
                              tail_idle_s=tail, source=source)
    rec = dataclasses.replace(rec, gnss=gnss)
    truth = {**truth, "map": map_truth(lot, cell_m, gnss_info)}
    return rec, truth, lot


def map_truth(lot: Lot, cell_m: float, gnss_info: dict) -> dict:
    """JSON-able map truth: drives, their drum k1, and the truth grid."""
    spec = lot.spec
    drives = []
    for m, d in enumerate(lot.drives):
        s, k = lot.k1_along[m]
        e, n = to_projected(spec, np.interp(s, d.s_m, d.x_m), np.interp(s, d.s_m, d.y_m))
        drives.append({"pass": m + 1, "lane": d.lane + 1,
                       "direction": "forward" if d.sense > 0 else "reverse",
                       "t_start_s": d.t0_s, "t_end_s": d.t1_s, "speed_m_s": d.speed_m_s,
                       "vibration_m": [d.vibration_from_m, d.vibration_to_m],
                       "vibration_s": [d.vibration_start_s, d.vibration_end_s],
                       "station_m": s, "easting_m": e, "northing_m": n, "k1_n_per_m": k})
    e0, n0, e1, n1 = np.array([p.bounds for p in lot.polygons]).T
    ce = np.arange(np.floor(e0.min() / cell_m), np.ceil(e1.max() / cell_m)) * cell_m + cell_m / 2
    cn = np.arange(np.floor(n0.min() / cell_m), np.ceil(n1.max() / cell_m)) * cell_m + cell_m / 2
    ge, gn = (a.ravel() for a in np.meshgrid(ce, cn))
    cells = lot.truth_cells(ge, gn)
    hit = cells["pass_count"] > 0
    lat, lon = to_wgs84(spec.epsg, spec.origin_e_m, spec.origin_n_m)
    return {
        "epsg": spec.epsg, "cell_m": cell_m, "lot": dataclasses.asdict(spec),
        "origin_latitude_deg": float(lat), "origin_longitude_deg": float(lon),
        "soil": dataclasses.asdict(lot.field.soil), "soft_spots_xy_m": lot.field.spots,
        "gnss": gnss_info, "drives": drives,
        "cells": {"easting_m": ge[hit], "northing_m": gn[hit],
                  "pass_count": cells["pass_count"][hit],
                  "k1_per_pass_n_per_m": cells["k1_per_drive"][:, hit]},
    }

"""A site rolled over days by several machines: one soil, one log per machine and day.

The soil is a field of Young's modulus ``E`` (:class:`~.lot_soil.Field`, its
values read as Pa) that compacts with every vibrating coverage by any machine,
in time order: the ``j``-th coverage of a point sees
``E_j = E_inf - (E_inf - first_ratio E_inf) rate^(j - 1)``. Each machine's
drum measures its own ``k1`` of that soil through the simulator's contact
law (:mod:`.lot_contact`, not the pipeline's formula): the mean ``E`` across
its width, its drum's width, radius and load. Each run plans its drives over
the lot (:func:`~.lot.plan`, lanes of its own drum width), and its log is
simulated through the roller's dynamics as :func:`~.lot_run.simulate_lot`
does. The truth per run: its drives' drum ``k1`` and ``E`` along their paths,
so that every cell's truth (pass count over all runs, last ``k1``, the soil's
``E`` under the drum) can be rebuilt.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import shapely

from ..model import Machine
from .lot import Drive, LotSpec, gnss_fixes, plan, to_projected
from .lot_contact import drum_k1
from .lot_run import Lot, pass_specs
from .lot_soil import ACROSS_POINTS, K1_STATION_M, Field, SoilSpec, draw_field, swept_polygon
from .run import simulate_run
from .sensors import SensorSpec


@dataclass(frozen=True)
class SiteRun:
    """One machine's log on one day: its machine (drum geometry and antenna
    set), its lane plan, when it starts and its file name."""

    machine: Machine
    spec: LotSpec
    t0_ns: int
    source: str
    omega_op_rad_s: float = 264.0
    zeta: float = 0.15


@dataclass(frozen=True)
class RunTruth:
    """A simulated run: its lot (plan and drum ``k1`` along each drive) and the
    soil's ``E`` (Pa) under its drum along each drive (stations, values)."""

    run: SiteRun
    lot: Lot
    e_along: list

    def truth_cells(self, easting_m: np.ndarray, northing_m: np.ndarray) -> dict:
        """Per cell centre: pass count of this run, and per drive the drum's
        ``k1`` and the soil's ``E`` when it passed vibrating (NaN elsewhere)."""
        out = self.lot.truth_cells(easting_m, northing_m)
        e_lot = dataclasses.replace(self.lot, k1_along=self.e_along)
        out["modulus_per_drive_pa"] = e_lot.truth_cells(easting_m, northing_m)["k1_per_drive"]
        return out


def _drum_modulus(spec: LotSpec, field: Field, d: Drive, earlier: list):
    """Stations (m) of a drive and the mean ``E`` (Pa) across its drum there,
    each point at its coverage count (``earlier``: every vibrating swept area
    before this drive, of any run)."""
    s = np.arange(0.0, d.s_m[-1] + K1_STATION_M / 2, K1_STATION_M)
    x, y = np.interp(s, d.s_m, d.x_m), np.interp(s, d.s_m, d.y_m)
    gx, gy = np.interp(s, d.s_m, np.gradient(d.x_m)), np.interp(s, d.s_m, np.gradient(d.y_m))
    norm = np.hypot(gx, gy)
    u = np.linspace(-spec.drum_width_m / 2, spec.drum_width_m / 2, ACROSS_POINTS)
    px, py = x[:, None] - u * gy[:, None] / norm[:, None], y[:, None] + u * gx[:, None] / norm[:, None]
    pe, pn = to_projected(spec, px, py)
    cov = np.ones(px.shape)
    for poly in earlier:
        cov += shapely.contains_xy(poly, pe, pn)
    return s, field.k1(px, py, cov).mean(axis=1)


def simulate_site(runs: list[SiteRun], soil: SoilSpec, sensors: SensorSpec, seed: int,
                  poisson: float = 0.3) -> tuple[list, list[RunTruth], Field]:
    """The logs of a site's runs, in time order, on one soil.

    Parameters
    ----------
    runs : list of SiteRun
        In time order; their lot specs share origin, bearing and CRS.
    soil : SoilSpec
        ``k1_plateau_n_per_m`` read as the plateau modulus ``E`` (Pa).
    sensors : SensorSpec
    seed : int
    poisson : float
        The soil's Poisson ratio (the contact law's ``E*``).

    Returns
    -------
    recordings : list of Recording
    truths : list of RunTruth
    field : Field
    """
    rng = np.random.Generator(np.random.PCG64(seed))
    field = draw_field(soil, runs[0].spec, rng)
    earlier: list = []
    recs, truths = [], []
    for run in runs:
        spec = dataclasses.replace(run.spec, drum_width_m=run.machine.drum_width_m,
                                   antenna_forward_m=run.machine.antenna_forward_m,
                                   antenna_left_m=run.machine.antenna_left_m)
        drives = plan(spec, rng)
        polys = [swept_polygon(spec, d) for d in drives]
        vib = [swept_polygon(spec, d, d.vibration_from_m, d.vibration_to_m) for d in drives]
        e_along, k1_along = [], []
        for m, d in enumerate(drives):
            s, e = _drum_modulus(spec, field, d, earlier + vib[:m])
            e_along.append((s, e))
            k1_along.append((s, drum_k1(run.machine, e, poisson, run.omega_op_rad_s,
                                        run.zeta)))
        earlier += vib
        lot = Lot(spec, drives, field, polys, vib, k1_along)
        passes = pass_specs(lot, run.omega_op_rad_s, run.zeta)
        duration = drives[-1].t1_s + 2.0
        gnss, _ = gnss_fixes(spec, drives, duration, rng)
        rec, _ = simulate_run(run.machine, passes, sensors, int(rng.integers(2**31)),
                              run.t0_ns, tail_idle_s=duration - drives[-1].vibration_end_s,
                              source=run.source)
        recs.append(dataclasses.replace(rec, gnss=gnss))
        truths.append(RunTruth(dataclasses.replace(run, spec=spec), lot, e_along))
    return recs, truths, field

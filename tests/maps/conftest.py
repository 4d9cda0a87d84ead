"""A simulated lot (geometry, soil, fixes) with stiffness tracks from its truth."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pipeline.recording import PassWindow
from pipeline.results.fit import PassResult, StiffnessTrack
from pipeline.simulate.lot import LotSpec, gnss_fixes
from pipeline.simulate.lot_run import RAMP_MAX_S, build_lot, lot_machine
from pipeline.simulate.lot_soil import SoilSpec
from pipeline.simulate.samples import paper_damped

#: Resolution and relative noise of the stand-in stiffness track.
TRACK_RESOLUTION_S = 0.5
TRACK_NOISE = 0.01


@dataclasses.dataclass
class LotCase:
    lot: object
    gnss: object
    machine: object
    windows: list
    results: list


def windows_and_results(lot, rng, with_track: bool = True):
    """One pass per drive; ``k1`` along its steady part from the truth, with noise."""
    windows, results = [], []
    for m, d in enumerate(lot.drives):
        t_on, t_off = d.vibration_start_s, d.vibration_end_s
        ramp = min(RAMP_MAX_S, (t_off - t_on) / 4)
        steady = (t_on + ramp, t_off - ramp)
        w = PassWindow(m + 1, t_on - 0.5, t_off + 0.5, (t_on, steady[0]), steady,
                       (steady[1], t_off))
        t = np.arange(steady[0], steady[1], TRACK_RESOLUTION_S)
        k1 = lot.drum_k1_at(m, t) * (1 + rng.normal(0, TRACK_NOISE, t.size))
        track = StiffnessTrack(t, k1, 0.94 * k1, 1.06 * k1, np.full(t.size, 4e4),
                               np.full(t.size, 264.0), "amplitude",
                               np.full(t.size, "good"), TRACK_RESOLUTION_S)
        row = {"k1_n_per_m": float(k1.mean()), "k1_low_n_per_m": float(0.95 * k1.mean()),
               "k1_high_n_per_m": float(1.05 * k1.mean()), "cmv": 10.0 + m,
               "omega_op_rad_s": 264.0, "a1_op_mm": 1.2}
        windows.append(w)
        results.append(PassResult("lot.mcap", m + 1, "ok", "", row,
                                  track=track if with_track else None))
    return windows, results


@pytest.fixture(scope="session")
def lot_case() -> LotCase:
    spec, soil = LotSpec(), SoilSpec()
    rng = np.random.Generator(np.random.PCG64(16))
    lot = build_lot(spec, soil, rng)
    gnss, _ = gnss_fixes(spec, lot.drives, lot.drives[-1].t1_s + 2.0, rng)
    windows, results = windows_and_results(lot, rng)
    return LotCase(lot, gnss, lot_machine(paper_damped(), spec), windows, results)


@pytest.fixture(scope="session")
def small_lot_result():
    """``data_samples/small_lot.mcap`` analysed (three lanes rolled three times each)."""
    from pipeline import chain

    path = Path(__file__).resolve().parents[2] / "data_samples" / "small_lot.mcap"
    return chain.analyze_file(str(path))

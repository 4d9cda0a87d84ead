"""Spot tests (plate, LWD) simulated from the lot's truth against the map's k1."""

from __future__ import annotations

import numpy as np

from pipeline.io.spot_tests import read_spot_tests, write_spot_tests
from pipeline.maps import SpotTests, build_lot_map
from pipeline.maps.projection import to_wgs84
from pipeline.maps.spots import prediction_interval
from pipeline.simulate.lot_soil import spot_tests


def _spots(lot, seed: int, per_type: int) -> SpotTests:
    s = spot_tests(lot.spec, lot.field, lot.vib_polygons, np.random.default_rng(seed), per_type)
    lat, lon = to_wgs84(lot.spec.epsg, s["easting_m"], s["northing_m"])
    return SpotTests(lat, lon, s["test_type"], s["modulus_pa"], "spots.csv")


def test_spot_regression_predicts_new_tests(lot_case, tmp_path):
    c = lot_case
    path = tmp_path / "spots.csv"
    write_spot_tests(path, _spots(c.lot, 1, 20))
    spots, notes = read_spot_tests(path)
    assert not notes and spots.modulus_pa.size == 40
    lot_map, _ = build_lot_map(c.gnss, c.machine, c.windows, c.results, spot_tests=spots)
    reg = lot_map.stats["spot_tests"]
    assert reg["matched"] == 40
    fresh = _spots(c.lot, 2, 40)  # new tests, predicted from the fit on the first 40
    for kind, fit in reg["by_type"].items():
        sel = fresh.test_type == kind
        probe, _ = build_lot_map(c.gnss, c.machine, c.windows, c.results,
                                 spot_tests=SpotTests(fresh.latitude_deg[sel],
                                                      fresh.longitude_deg[sel],
                                                      fresh.test_type[sel],
                                                      fresh.modulus_pa[sel]))
        k1 = np.array([p["k1_n_per_m"] for p in probe.stats["spot_tests"]["points"]])
        _, lo, hi = prediction_interval(fit, k1)
        inside = (fresh.modulus_pa[sel] >= lo) & (fresh.modulus_pa[sel] <= hi)
        print(f"\n{kind}: modulus = {fit['intercept_pa'] / 1e6:.1f} MPa + "
              f"{fit['slope_pa_per_n_per_m']:.2f} Pa per N/m x k1, R2 {fit['r2']:.2f} "
              f"(n={fit['n']}); 95 % prediction interval holds {100 * inside.mean():.0f} % of "
              f"{sel.sum()} new tests", end="")
        assert fit["r2"] >= 0.5
        assert inside.mean() >= 0.85
    assert reg["all"]["n"] == 40


def test_bad_rows_are_named(tmp_path):
    p = tmp_path / "spots.csv"
    p.write_text("latitude_deg,longitude_deg,test_type,modulus_mpa\n48.1,11.5,LWD,80\n"
                 "x,11.5,LWD,80\n48.1,11.5,plate,\n")
    spots, notes = read_spot_tests(p)
    assert spots.modulus_pa.tolist() == [80e6]
    assert [n.split(": ")[-1].split(" ")[1] for n in notes] == ["3", "4"]
    assert all(n.startswith("spots.csv: spot tests: row") for n in notes)

"""The site's parts on their own: the modulus formula, the lot file, the site
grid and the store's partitions."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.maps.footprint import SITE_ROW, Grid
from pipeline.site import modulus, store
from pipeline.site.lots import lot_cells, read_lots
from pipeline.site.lots import projected as lot_projected


def _lundberg_k1(e_star: float, force: float, width: float, radius: float, c: float) -> float:
    b = math.sqrt(4 * force * radius / (math.pi * width * e_star))
    return math.pi * e_star * width / (2 * (c + math.log(width / b)))


@pytest.mark.parametrize("constant", [modulus.C_TANGENT, modulus.C_SECANT])
def test_modulus_inverts_lundbergs_formula(constant):
    for e_star in (1e7, 5e7, 2e8):
        k = _lundberg_k1(e_star, 8e4, 2.1, 0.75, constant)
        got = float(modulus.plane_modulus_pa(k, 8e4, 2.1, 0.75, constant))
        assert got == pytest.approx(e_star, rel=1e-9)


def test_secant_and_tangent_differ_by_about_ten_percent():
    k = 3e7
    tan = float(modulus.plane_modulus_pa(k, 8e4, 2.1, 0.75, modulus.C_TANGENT))
    sec = float(modulus.plane_modulus_pa(k, 8e4, 2.1, 0.75, modulus.C_SECANT))
    assert 1.07 < sec / tan < 1.12


def test_pass_modulus_interval_and_missing_geometry():
    machine = {"machine_id": "m", "m1_kg": 2000.0, "m2_kg": 4500.0, "m23_kgm": 1000.0,
               "a_m": 1.0, "b_m": 2.0, "drum_width_m": 2.1, "drum_radius_m": 0.75}
    row = {"k1_n_per_m": 2e7, "k1_low_n_per_m": 1.9e7, "k1_high_n_per_m": 2.1e7,
           "c1_ns_per_m": 5e4, "omega_op_rad_s": 264.0, "a1_op_mm": 1.1}
    out = modulus.pass_modulus(row, machine)
    assert out["modulus_low_mn_per_m2"] < out["modulus_mn_per_m2"] < out["modulus_high_mn_per_m2"]
    assert 20 < out["modulus_mn_per_m2"] < 50 and out["poisson_ratio"] == 0.3
    soft = modulus.pass_modulus(row, machine, poisson=0.45)["modulus_mn_per_m2"]
    assert soft == pytest.approx(out["modulus_mn_per_m2"] * (1 - 0.45 ** 2) / (1 - 0.09))
    assert modulus.pass_modulus(row, {**machine, "drum_radius_m": float("nan")})[
        "modulus_mn_per_m2"] is None
    assert modulus.pass_modulus({"k1_n_per_m": None}, machine)["modulus_mn_per_m2"] is None
    assert modulus.static_load_n(2000, 4500, 1000, 1, 2) == pytest.approx(45764.4, rel=1e-5)


def test_site_ids_do_not_depend_on_the_window():
    a = Grid(32632, 0.5, 691_000.0, 5_334_000.0, 100, 100)
    b = Grid(32632, 0.5, 690_990.0, 5_333_995.0, 300, 300)
    cell_a = np.array([0, 101, 9999])
    e, n = a.centres(cell_a)
    col_b = np.floor((e - b.e0_m) / b.cell_m).astype(int)
    row_b = np.floor((n - b.n0_m) / b.cell_m).astype(int)
    assert np.array_equal(a.site_ids(cell_a), b.site_ids(row_b * b.nx + col_b))
    assert a.site_ids(np.array([0]))[0] == 10_668_000 * SITE_ROW + 1_382_000


def _lot_doc(props: dict, ring=None) -> dict:
    ring = ring or [[11.0, 48.0], [11.001, 48.0], [11.001, 48.0005], [11.0, 48.0005],
                    [11.0, 48.0]]
    return {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": props,
         "geometry": {"type": "Polygon", "coordinates": [ring]}}]}


def test_lot_file_is_read_and_its_area_gridded(tmp_path):
    p = tmp_path / "lots.geojson"
    p.write_text(json.dumps(_lot_doc({"name": "north", "target_passes": 4,
                                      "poisson_ratio": 0.35})))
    (lot,) = read_lots(p)
    assert (lot.name, lot.target_passes, lot.poisson_ratio) == ("north", 4, 0.35)
    poly = lot_projected(lot, 32632)
    ids = lot_cells(poly, 0.5)
    assert ids.size * 0.25 == pytest.approx(poly.area, rel=0.05)


@pytest.mark.parametrize("props, geometry, words", [
    ({"target_passes": 2.5}, None, "whole number"),
    ({"target_k1_n_per_m": -1}, None, "> 0"),
    ({"poisson_ratio": 0.7}, None, "poisson_ratio"),
    ({}, {"type": "Point", "coordinates": [11.0, 48.0]}, "Polygon"),
])
def test_bad_lot_files_are_refused(tmp_path, props, geometry, words):
    doc = _lot_doc(props)
    if geometry is not None:
        doc["features"][0]["geometry"] = geometry
    p = tmp_path / "lots.geojson"
    p.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=words):
        read_lots(p)


def test_machine_ids_make_safe_distinct_partitions():
    a, b = store.machine_slug("../../etc"), store.machine_slug("..//..\\etc")
    assert "/" not in a and "\\" not in a and not a.startswith(".") and a != b
    assert store.day_of(1_780_300_800_000_000_000) == "2026-06-01"
    assert store.part_path("passes", "2026-06-01", "r", "ab").startswith(
        "passes/day=2026-06-01/machine=r-")

"""A site's report opens on the site: its lots' verdicts and the site's map
(over every log in the store), and ``site.rrd`` holds that map."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import rerun as rr

from pipeline.outputs.report.page import report_html
from pipeline.outputs.report.site import lot_verdict, shows_site, site_outputs
from tests.outputs.rerun.test_rerun_log import read_entity

ROW = 10**8


def _site(n: int = 6):
    """A 3 x 2 block of site cells, two without k1, in UTM zone 32N."""
    cols, rows = np.tile(np.arange(3), 2) + 1383000, np.repeat(np.arange(2), 3) + 10669400
    k1 = [2.0e7, 2.2e7, None, 2.5e7, None, 1.8e7][:n]
    cells = {"cell_id": (rows * ROW + cols).tolist(), "pass_count": [3, 4, 2, 5, 1, 3],
             "k1_last_n_per_m": k1,
             "k1_last_source": ["track" if v is not None else "" for v in k1]}
    return SimpleNamespace(cells=cells, epsg=32632, cell_m=0.5)


LOT_SHORT = {"name": "lot A", "area_at_every_target_pct": 40.0, "roll_again_areas": 1,
             "targets": {"passes": 4, "k1_n_per_m": None, "modulus_mn_per_m2": 45.0},
             "roll_again": [{"area_m2": 0.75, "centre_latitude_deg": 48.1368,
                             "centre_longitude_deg": 11.5741,
                             "lacks": {"passes": {"cells": 3, "unrolled_cells": 0,
                                                  "pass_count_min": 1}}}]}


def _doc(lots):
    return {"inputs": 2, "lots": lots,
            "map": {"cells": 6, "area_m2": 1.5, "machines": ["roller-a", "roller-b"]}}


def test_a_lot_verdict_is_accepted_or_roll_again():
    ok, text = lot_verdict({"name": "lot B", "area_at_every_target_pct": 100.0,
                            "roll_again": [], "targets": {"passes": 4}})
    assert ok and text == "lot B: accepted: every target met over its whole area (4 passes)."
    ok, text = lot_verdict(LOT_SHORT)
    assert not ok and text.startswith("lot A: roll again: 40 % of its area meets every target;")


def test_the_report_opens_on_the_sites_verdict_and_map(tmp_path):
    rr.set_strict_mode(True)
    site = _site()
    ids = site.cells["cell_id"][:3]
    outcome = SimpleNamespace(site=site, doc=_doc([LOT_SHORT]),
                              roll_again=[("lot A", ids, LOT_SHORT["roll_again"][0])])
    records = [{"map": {"epsg": 32632}}, {"map": {"epsg": 32632}}]
    first = site_outputs(tmp_path, records, outcome)
    page = report_html([], first)
    # the site's block comes before the run summary: the first screen
    assert page.index('id="site"') < page.index('id="run-summary"')
    assert "The site: 2 logs, 2 machines, 6 cells rolled" in page
    assert "lot A: roll again" in page and "3 cells short of the passes (fewest 1)" in page
    assert 'alt="the site\'s map"' in page and "Grey, hatched: rolled, no k1 (2 cells" in page
    rrd = tmp_path / "site.rrd"
    ((doc,),) = read_entity(rrd, "/map/caption", static=True)["TextDocument:text"]
    assert "over 2 logs" in doc and "- lot A: roll again" in doc
    (pts,) = read_entity(rrd, "/map/geo/last", static=True)["GeoPoints:positions"]
    assert len(pts) == 6


def test_a_single_file_without_lots_keeps_the_files_first_screen(tmp_path):
    (tmp_path / "site.rrd").write_bytes(b"stale")
    outcome = SimpleNamespace(site=_site(), doc=_doc([]), roll_again=[])
    assert not shows_site([{"map": {}}, {"entry": {}}], outcome.doc)
    assert site_outputs(tmp_path, [{"map": {}}], outcome) == ""
    assert not (tmp_path / "site.rrd").exists()  # an earlier run's is not left stale

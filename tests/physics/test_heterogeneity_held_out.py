"""The heterogeneity test on a held-out batch of the independent simulator:
the first :data:`TEST_LOGS` of its 12 logs (72 of 108 passes: two logs per
machine, one with the phase pulse and one without, so that CI stays short;
the whole batch gave 0/36 false alarms and 36/36 at 5 % and 10 %), four machines (the paper's roller at both amplitudes, a heavy
single-drum and a light one), even soil and random fields of 5 % and 10 %
log-RMS correlated over 3-10 m at 2-6 km/h (1.8-18 s), over lanes of 20-40 m
(:mod:`.heterogeneity_batch`), a seed drawn after the threshold was fixed
(neither the calibration's nor the benchmark's held-out batch). Read back through
the whole chain (``analyze_file``): a pass is called varying when its row
carries the heterogeneity test's warning that the soil varies along the
lane.

Printed (``pytest -s``): per machine, the false-alarm rate on even soil and
the power at 5 % and 10 % RMS; the even-soil ratios' median.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.fit import heterogeneity as het

from .heterogeneity_batch import KINDS, TEST_SEED, hetero_plans, pass_level
from .honesty_batch import analyzed_passes, cache_folder

pytestmark = pytest.mark.slow

#: the heterogeneity warning's own words (the sweep's ends disagreeing, in
#: :mod:`pipeline.fit.verdict`, also says the soil varies along the lane)
VARIES = "short-lag noise"
#: logs of the batch run here (the rng draws log by log: the first ones of the
#: 12-log batch, unchanged)
TEST_LOGS = 8


@pytest.fixture(scope="module")
def passes(request):
    plans = hetero_plans(TEST_SEED, TEST_LOGS, f"hettest{TEST_SEED}-")
    got = analyzed_passes(cache_folder(request, "heterogeneity-held-out"), plans)
    return [(name.split("-")[-1], result, truth) for name, log in got.items()
            for result, truth in log]


def _called(result) -> bool:
    return VARIES in str(result.row.get("warnings", ""))


def _rates(passes, kind: str) -> dict[float, tuple[int, int]]:
    out = {}
    for sd in (0.0, 0.05, 0.10):
        sel = [r for k, r, t in passes if kind in ("all", k) and pass_level(t) == sd]
        out[sd] = (sum(_called(r) for r in sel), len(sel))
    return out


def test_false_alarms_and_power_on_the_held_out_batch(passes):
    print("\nmachine: false alarms on even soil; power at 5 % RMS; at 10 % RMS")
    for kind in (*KINDS, "all"):
        f = _rates(passes, kind)
        print(f"  {kind}: " + "; ".join(f"{n}/{m} ({100 * n / max(m, 1):.1f} %)"
                                        for n, m in f.values()))
    f = _rates(passes, "all")
    # three passes per level and log, every one judged
    assert f[0.0][1] >= 3 * TEST_LOGS and f[0.05][1] >= 3 * TEST_LOGS
    assert f[0.0][0] / f[0.0][1] <= 0.05
    assert f[0.05][0] / f[0.05][1] >= 0.80
    assert f[0.10][0] / f[0.10][1] >= 0.80


def test_even_soil_ratio_is_about_one(passes):
    """The ratio's null level: the track's variance about its median is its
    short-lag noise's on even soil (the statistic measures what it says)."""
    even = np.array([r.row["k1_track_heterogeneity"] for _, r, t in passes
                     if pass_level(t) == 0])
    even = even[np.isfinite(even)]
    print(f"\neven soil: k1_track_heterogeneity median {np.median(even):.3f}, "
          f"range {even.min():.3f} to {even.max():.3f} ({even.size} passes)")
    assert abs(np.median(even) - 1.0) <= 0.05


def test_the_row_holds_the_modules_test(passes):
    """The column and the warning are the module's test of the pass's track."""
    for _, r, _ in passes:
        tr = r.track
        got = het.heterogeneity_test(tr.t_s, tr.k1_n_per_m, tr.resolution_s)
        col = r.row["k1_track_heterogeneity"]
        assert (math.isnan(col) and math.isnan(got.ratio)) or col == pytest.approx(got.ratio)
        assert _called(r) == got.varies

"""The compaction curve and its plateau call."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.fit import compaction_curve
from pipeline.results.fit import PassResult

Z95 = 1.959963984540054


def _result(pass_no, k1, rel_std=0.002, status="ok"):
    lo, hi = k1 * math.exp(-Z95 * rel_std), k1 * math.exp(Z95 * rel_std)
    row = {"pass": pass_no, "status": status, "k1_n_per_m": k1 if status == "ok" else math.nan,
           "k1_low_n_per_m": lo, "k1_high_n_per_m": hi}
    return PassResult("f.mcap", pass_no, status, "", row)


def test_gains_and_their_intervals():
    rs = [_result(1, 1e7), _result(2, 2e7), _result(3, 4e7, rel_std=0.01)]
    c = compaction_curve(rs[::-1])  # any order in
    assert list(c.pass_no) == [1, 2, 3]
    assert np.isnan(c.gain_pct[0])
    assert c.gain_pct[1:] == pytest.approx([100.0, 100.0])
    # combined log sigma of passes 2 and 3: hypot(0.002, 0.01)
    s = math.hypot(0.002, 0.01)
    assert c.gain_low_pct[2] == pytest.approx(100 * (2 * math.exp(-Z95 * s) - 1))
    assert c.gain_high_pct[2] == pytest.approx(100 * (2 * math.exp(Z95 * s) - 1))
    assert not c.plateau
    assert "still gaining" in c.message


def test_plateau_when_the_last_gain_is_small_within_its_uncertainty():
    c = compaction_curve([_result(1, 3e7), _result(2, 3.6e7), _result(3, 3.62e7)])
    assert c.plateau
    assert "pass 3 added +0.6 %" in c.message and "levelled off" in c.message


def test_undecided_when_the_interval_straddles_the_threshold():
    c = compaction_curve([_result(1, 3e7, 0.02), _result(2, 3.06e7, 0.02)])
    assert not c.plateau
    assert "cannot yet tell" in c.message


def test_passes_without_k1_are_left_out():
    rs = [_result(1, 1e7), _result(2, 0, status="loss_of_contact"), _result(3, 1.5e7)]
    c = compaction_curve(rs)
    assert list(c.pass_no) == [1, 3]
    assert c.gain_pct[1] == pytest.approx(50.0)
    assert compaction_curve([]).message.startswith("no pass was fitted")
    assert "only pass 1" in compaction_curve(rs[:1]).advice

"""The map's command-line options reach the map stage; bad values are refused."""

from __future__ import annotations

import pytest

from pipeline.batch import _map_options
from pipeline.cli import build_parser


def test_options_reach_the_map():
    args = build_parser().parse_args(["analyze", "x.mcap", "--out", "o", "--cell", "0.25",
                                      "--target-k1", "3e7", "--target-passes", "4"])
    assert _map_options(args) == {"cell_m": 0.25, "target_k1_n_per_m": 3e7,
                                  "target_passes": 4}
    plain = build_parser().parse_args(["analyze", "x.mcap", "--out", "o"])
    assert _map_options(plain) == {}  # defaults: the map's own (0.5 m cells)


@pytest.mark.parametrize("bad", [["--cell", "0"], ["--cell", "-1"], ["--target-passes", "0"],
                                 ["--target-k1", "nan"]])
def test_bad_values_are_refused(bad, capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["analyze", "x.mcap", "--out", "o", *bad])
    assert bad[0] in capsys.readouterr().err

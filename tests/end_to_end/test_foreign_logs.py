"""The three documented input profiles end to end: ``analyze --input PROFILE`` on a
ROS 2 bag (written by mcap-ros2-support's writer), a generic JSON logger's MCAP and
a semicolon / decimal-comma DAQ export in g, each made from one simulated pass
with known ``k1``, against the truth and against the contract-format log."""

from __future__ import annotations

import csv

import pytest

from pipeline.io.machine_file import write_machine_toml
from pipeline.io.mcap.writer import write_mcap
from pipeline.simulate.profiles import PassSpec
from pipeline.simulate.run import simulate_run
from pipeline.simulate.samples import paper_damped
from pipeline.simulate.sensors import SensorSpec

from ..foreign_logs import PROFILES, write_daq_csv, write_ros2, write_vendor_json
from .conftest import analyze

T0_NS = 1_781_690_000_000_000_000
K1_N_PER_M = 2.5e7


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """One pass with run-up and run-down, as each logger writes it; its truth."""
    rec, truth = simulate_run(paper_damped(), [PassSpec(K1_N_PER_M, 0.15, 264.0,
                                                        idle_before_s=2.0, run_up_s=4.0,
                                                        steady_s=6.0, run_down_s=3.0)],
                              SensorSpec(), seed=1414, t0_ns=T0_NS, source="one_pass")
    d = tmp_path_factory.mktemp("foreign")
    write_mcap(d / "contract.mcap", rec)
    write_ros2(d / "ros2_bag.mcap", rec)
    write_vendor_json(d / "vendor.mcap", rec)
    write_daq_csv(d / "daq_export.csv", rec)
    write_machine_toml(d / "daq_export.machine.toml", rec.machine)
    return d, truth["passes"][0]


def _rows(folder, out, name, *args):
    proc = analyze(folder / name, "--out", out / name, "--quiet", *args)
    assert proc.returncode == 0, proc.stderr
    with open(out / name / "passes.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def contract_row(logs, tmp_path_factory):
    (row,) = _rows(logs[0], tmp_path_factory.mktemp("contract"), "contract.mcap")
    assert row["status"] == "ok", row["message"]
    return row


@pytest.mark.parametrize("name, profile", [("ros2_bag.mcap", "ros2_imu"),
                                           ("vendor.mcap", "vendor_json"),
                                           ("daq_export.csv", "daq_semicolon")])
def test_profile_end_to_end_k1_against_the_truth(logs, contract_row, tmp_path, name, profile):
    folder, truth = logs
    (row,) = _rows(folder, tmp_path, name, "--input", PROFILES[profile])
    assert row["status"] == "ok", row["message"]
    k1, lo, hi = (float(row[c]) for c in ("k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m"))
    assert lo <= truth["k1_n_per_m"] <= hi, (k1, lo, hi)
    assert abs(k1 / truth["k1_n_per_m"] - 1.0) < 0.01
    # the same log written to the contract gives the same answer
    assert abs(k1 / float(contract_row["k1_n_per_m"]) - 1.0) < 0.002
    print(f"{profile}: k1 {k1:.6g} N/m, error {100 * (k1 / truth['k1_n_per_m'] - 1):+.3f} %, "
          f"interval [{lo:.6g}, {hi:.6g}], contract {float(contract_row['k1_n_per_m']):.6g}")

"""The live source: a bounded poll on sizes, CSV read to its last line."""

from __future__ import annotations

import threading
import time

from pipeline.live.source import LogSource, csv_snapshot
from pipeline.live.state import CLOSE_MARGIN_S, closed
from pipeline.recording import PassWindow


def test_wait_returns_when_a_file_grows(tmp_path):
    log = tmp_path / "a.mcap"
    log.write_bytes(b"x")
    src = LogSource(tmp_path, poll_s=0.05)
    assert src.look() == [str(log)]
    assert src.wait(0.2) == []  # nothing grew: the timeout, not a busy loop

    def grow():
        time.sleep(0.1)
        with open(log, "ab") as fh:
            fh.write(b"y")
    threading.Thread(target=grow).start()
    t0 = time.monotonic()
    assert src.wait(5.0) == [str(log)]
    assert time.monotonic() - t0 < 1.0
    assert src.idle_s() < 0.5


def test_folder_lists_logs_in_order_and_skips_temporaries(tmp_path):
    for name in ("run_001.mcap", "run_000.mcap", ".run_002.mcap.tmp", "notes.txt", "b.csv"):
        (tmp_path / name).write_bytes(b"")
    src = LogSource(tmp_path)
    assert [p.rsplit("/", 1)[-1] for p in src.files()] == ["b.csv", "run_000.mcap",
                                                           "run_001.mcap"]
    assert src.growing().endswith("run_001.mcap")


def test_stop_ends_the_wait(tmp_path):
    stop = threading.Event()
    stop.set()
    t0 = time.monotonic()
    LogSource(tmp_path, poll_s=0.05).wait(10.0, stop)
    assert time.monotonic() - t0 < 0.5


def test_csv_snapshot_stops_at_the_last_complete_line(tmp_path):
    log = tmp_path / "x.csv"
    log.write_bytes(b"time_s,a\n0,1\n0.001,2\n0.002,")
    snap = csv_snapshot(log, tmp_path / "snap")
    assert snap.name == "x.csv"
    assert snap.read_bytes() == b"time_s,a\n0,1\n0.001,2\n"


def test_a_pass_closes_once_data_run_past_its_end():
    w = PassWindow(1, 2.0, 20.0, None, None, None)
    assert closed([w], 20.0 + CLOSE_MARGIN_S) == [w]
    assert closed([w], 20.0 + CLOSE_MARGIN_S / 2) == []

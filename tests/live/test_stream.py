"""The live view's proxy listens on the loopback only, stops with the run,
and keeps the history for a viewer that connects late."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import time
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

rr = pytest.importorskip("rerun")

from pipeline.live.open_pass import OpenTrack  # noqa: E402
from pipeline.live.stream import SERVER_MEMORY_LIMIT, LiveView, Proxy, rerun_binary  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listeners(port: int) -> list[str]:
    """Local addresses (hex, as /proc/net/tcp writes them) listening on ``port``."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.rsplit(":", 1)
            if int(p, 16) == port and state == "0A":  # LISTEN
                out.append(addr)
    return out


def test_proxy_on_loopback_streams_and_stops():
    rr.set_strict_mode(True)
    port = _free_port()
    proxy = Proxy("127.0.0.1", port)
    try:
        assert _listeners(port) == ["0100007F"]  # 127.0.0.1, nothing else
        view = LiveView(proxy.url)
        view.table([{"source": "a.mcap", "pass": 1, "status": "ok", "k1_n_per_m": 2e7,
                     "k1_low_n_per_m": 1.9e7, "k1_high_n_per_m": 2.1e7,
                     "t_start_s": 1.0, "t_end_s": 21.0}])
        view.close()
    finally:
        proxy.stop()
    assert proxy.proc.poll() is not None
    assert _listeners(port) == []


def _late_client(url: str, save: Path) -> subprocess.Popen:
    """A viewer that connects late, headless: the viewer binary saving what it
    receives from ``url`` (its own server on the loopback, a free port)."""
    cmd = [rerun_binary(), url, "--save", str(save), "--bind", "127.0.0.1",
           "--port", str(_free_port())]
    return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def _entities(path: Path) -> set[str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a file saved from a stream has no footer
        reader = rr.chunk.RrdReader(str(path))
        return {str(c.entity_path) for c in reader.stream().to_chunks()}


def test_late_viewer_gets_the_history(tmp_path):
    """What was streamed before a viewer connects reaches it when it does: the
    proxy keeps the history, up to its memory limit."""
    rr.set_strict_mode(True)
    proxy = Proxy("127.0.0.1", _free_port())
    client = None
    try:
        assert proxy.proc.args[-2:] == ["--server-memory-limit", SERVER_MEMORY_LIMIT]
        view = LiveView(proxy.url)
        ot = OpenTrack(3, SimpleNamespace(t_s=np.arange(5) * 0.1, k1_n_per_m=np.full(5, 2e7)))
        view.open_track("a.mcap", 1_780_000_000 * 10**9, ot)
        view.table([{"source": "a.mcap", "pass": 1, "status": "ok", "k1_n_per_m": 2e7,
                     "k1_low_n_per_m": 1.9e7, "k1_high_n_per_m": 2.1e7,
                     "t_start_s": 1.0, "t_end_s": 21.0}])
        view.stream.flush()
        time.sleep(1.0)  # sent and held by the proxy before anyone connects
        save = tmp_path / "late.rrd"
        client = _late_client(proxy.url, save)
        want = {"/passes/table", "/stiffness/open/a.mcap"}
        deadline = time.monotonic() + 30
        seen: set[str] = set()
        while not want <= seen and time.monotonic() < deadline:
            time.sleep(0.5)
            if save.is_file() and save.stat().st_size:
                with contextlib.suppress(Exception):  # a record still being written
                    seen = _entities(save)
        assert want <= seen, seen
        view.close()
    finally:
        if client is not None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(client.pid, signal.SIGTERM)
            client.wait(timeout=10)
        proxy.stop()

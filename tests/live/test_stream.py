"""The live view's proxy listens on the loopback only, and stops with the run."""

from __future__ import annotations

import socket

import pytest

rr = pytest.importorskip("rerun")

from pipeline.live.stream import LiveView, Proxy  # noqa: E402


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

"""The live view (``live --serve``): a Rerun gRPC stream on the loopback.

``rr.serve_grpc()`` (rerun-sdk 0.41) listens on every interface and has no
bind argument, so the stream goes through the viewer binary's own proxy,
started here bound to ``--bind`` (127.0.0.1 unless told otherwise) in its own
process group and stopped with it: ``rerun --serve-grpc --bind ADDR --port N``.
The proxy buffers what it forwards (up to ``--server-memory-limit``), so a
viewer that connects late, ``rerun --connect rerun+http://ADDR:N/proxy``,
gets the history.

What is streamed, with a layout (:func:`blueprint`): the stiffness of each
finished pass (its track along the pass, and its ``k1`` with the 95 %
interval at the pass's end) and the provisional track of the open pass
(``stiffness/open/<file>``, :mod:`pipeline.live.open_pass`) on the ``time``
timeline (UTC), the pass table as a markdown document, and the current pass
(the vibrator speed as it arrives, and a line of text).
"""

from __future__ import annotations

import contextlib
import importlib.util
import math
import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

#: What the proxy may hold for late viewers.
SERVER_MEMORY_LIMIT = "512MiB"
#: Seconds to wait for the proxy to listen.
START_TIMEOUT_S = 20.0
TIMELINE = "time"


def rerun_binary() -> str:
    """The viewer binary inside the installed ``rerun_cli`` package (not the
    Python wrapper on PATH, which would start it as a child of its own)."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("the rerun viewer binary (package rerun_cli) is not installed")
    path = Path(next(iter(spec.submodule_search_locations))) / "rerun"
    if not path.is_file():
        raise RuntimeError(f"no rerun binary in {path.parent}")
    return str(path)


def _listening(addr: str, port: int) -> bool:
    with contextlib.suppress(OSError), socket.create_connection((addr, port), timeout=0.2):
        return True
    return False


class Proxy:
    """The viewer binary's gRPC proxy, in its own process group."""

    def __init__(self, bind: str = "127.0.0.1", port: int = 9876,
                 memory_limit: str = SERVER_MEMORY_LIMIT) -> None:
        self.bind, self.port = bind, int(port)
        if _listening(self._connect_addr(), self.port):
            raise RuntimeError(f"port {self.port} on {bind} is taken; give another --port")
        cmd = [rerun_binary(), "--serve-grpc", "--bind", bind, "--port", str(self.port),
               "--server-memory-limit", memory_limit]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, start_new_session=True)
        deadline = time.monotonic() + START_TIMEOUT_S
        while not _listening(self._connect_addr(), self.port):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"the rerun proxy did not start on {bind}:{self.port}")
            time.sleep(0.1)

    def _connect_addr(self) -> str:
        # a proxy on every interface is reached through the loopback
        return "127.0.0.1" if self.bind in ("0.0.0.0", "::", "") else self.bind

    @property
    def url(self) -> str:
        host = self._connect_addr()
        host = f"[{host}]" if ":" in host else host
        return f"rerun+http://{host}:{self.port}/proxy"

    def stop(self) -> None:
        """Stop the proxy's process group (it and anything it started)."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


def blueprint() -> rrb.Blueprint:
    """The live view's layout: the stiffness (finished passes' tracks, the open
    pass's provisional points, each pass's ``k1`` and interval) above, the
    pass table, the vibrator speed and the current pass's line below."""
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.TimeSeriesView(origin="/stiffness", name="stiffness k1 (N/m)"),
            rrb.Horizontal(
                rrb.TextDocumentView(origin="/passes/table", name="passes"),
                rrb.Vertical(
                    rrb.TimeSeriesView(origin="/current", name="vibrator speed (rpm)"),
                    rrb.TextDocumentView(origin="/current/status", name="current pass"),
                    row_shares=[3, 1]),
                column_shares=[3, 2]),
            row_shares=[3, 2]),
        collapse_panels=True)


def _num(v) -> float:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return math.nan
    return v


class LiveView:
    """The stream of one live run to the proxy at ``url``."""

    def __init__(self, url: str, name: str = "live") -> None:
        self.stream = rr.RecordingStream("roller_compaction_live", recording_id=name)
        self.stream.connect_grpc(url)
        self.stream.send_blueprint(blueprint())
        self.speed_sent_s: dict[str, float] = {}
        self.open_sent: dict[str, tuple[int, float]] = {}  # source -> (pass, last t sent)

    def passes(self, fr, indices: list[int]) -> None:
        """The stiffness of the newly finished passes ``indices`` of ``fr``."""
        t0 = int(fr.t0_ns) / 1e9
        for p in fr.passes:
            if p.result.pass_no not in indices:
                continue
            tr = p.result.track
            if tr is not None and tr.t_s.size:
                self.stream.send_columns(
                    f"stiffness/track/{fr.source}",
                    indexes=[rr.TimeColumn(TIMELINE, timestamp=t0 + np.asarray(tr.t_s, float))],
                    columns=rr.Scalars.columns(scalars=np.asarray(tr.k1_n_per_m, float)))
            row = p.result.row
            self.stream.set_time(TIMELINE, timestamp=t0 + _num(row.get("t_end_s")))
            for key in ("k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m"):
                value = _num(row.get(key))
                if math.isfinite(value):
                    self.stream.log(f"stiffness/pass/{key}", rr.Scalars(value))

    def open_track(self, source: str, t0_ns: int, ot) -> None:
        """The provisional track points of the open pass ``ot`` not yet sent."""
        tr = ot.track
        last_pass, last_t = self.open_sent.get(source, (ot.pass_no, -math.inf))
        after = last_t if last_pass == ot.pass_no else -math.inf
        keep = (np.asarray(tr.t_s, float) > after) & np.isfinite(tr.k1_n_per_m)
        if not keep.any():
            return
        t = int(t0_ns) / 1e9 + np.asarray(tr.t_s, float)[keep]
        self.stream.send_columns(
            f"stiffness/open/{source}", indexes=[rr.TimeColumn(TIMELINE, timestamp=t)],
            columns=rr.Scalars.columns(scalars=np.asarray(tr.k1_n_per_m, float)[keep]))
        self.open_sent[source] = (ot.pass_no, float(np.asarray(tr.t_s, float)[keep][-1]))

    def table(self, rows: list[dict]) -> None:
        """The pass table, as markdown."""
        lines = ["| source | pass | status | k1 (N/m) | 95 % interval (N/m) | t (s) |",
                 "|---|---|---|---|---|---|"]
        for r in rows:
            k1, lo, hi = (_num(r.get(k)) for k in ("k1_n_per_m", "k1_low_n_per_m",
                                                    "k1_high_n_per_m"))
            lines.append(f"| {r.get('source')} | {r.get('pass')} | {r.get('status')} | "
                         f"{_g(k1)} | {_g(lo)} .. {_g(hi)} | "
                         f"{_num(r.get('t_start_s')):.1f} .. {_num(r.get('t_end_s')):.1f} |")
        # static: the newest table whatever time the viewer's cursor is at
        self.stream.log("passes/table", rr.TextDocument("\n".join(lines),
                                                          media_type="text/markdown"),
                        static=True)

    def current(self, rec, text: str) -> None:
        """The current pass: the speed samples not yet sent, and ``text``."""
        sp = rec.speed
        t0 = int(rec.t0_ns) / 1e9
        if sp is not None and sp.t_s.size:
            after = self.speed_sent_s.get(rec.source, -math.inf)
            i = int(np.searchsorted(sp.t_s, after, side="right"))
            if i < sp.t_s.size:
                self.stream.send_columns(
                    f"current/{rec.source}/vibrator_rpm",
                    indexes=[rr.TimeColumn(TIMELINE, timestamp=t0 + sp.t_s[i:])],
                    columns=rr.Scalars.columns(scalars=np.asarray(sp.rpm[i:], float)))
                self.speed_sent_s[rec.source] = float(sp.t_s[-1])
        self.stream.log("current/status", rr.TextDocument(text), static=True)

    def close(self) -> None:
        self.stream.flush()
        self.stream.disconnect()


def _g(v: float) -> str:
    return f"{v:.3g}" if math.isfinite(v) else ""

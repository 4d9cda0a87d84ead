"""What ``live`` says on the terminal (stderr): a line per finished pass, and
on a terminal a live line for the pass still running, rewritten in place.
Standard library only."""

from __future__ import annotations

import math
import sys


def _g(v) -> str:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return ""
    return f"{v:.3g}" if math.isfinite(v) else ""


def pass_line(row: dict) -> str:
    """One finished pass: file, index, status, k1 with its interval, window."""
    k1 = _g(row.get("k1_n_per_m"))
    stiff = (f"k1 = {k1} N/m [{_g(row.get('k1_low_n_per_m'))}, "
             f"{_g(row.get('k1_high_n_per_m'))}]") if k1 else "k1 empty"
    line = (f"{row.get('source')} pass {row.get('pass')}: {row.get('status')}, {stiff}, "
            f"t = {_g(row.get('t_start_s'))} .. {_g(row.get('t_end_s'))} s")
    msg = str(row.get("message") or "")
    if msg and row.get("status") != "ok":
        line += f" ({msg.splitlines()[0][:100]})"
    return line


def current_line(name: str, window, end_s: float, rpm: float | None) -> str:
    """The pass still running (or the wait for one) in ``name``."""
    speed = "" if rpm is None or not math.isfinite(rpm) else f", vibrator {rpm:.0f} rpm"
    if window is None:
        return f"{name}: data to t = {end_s:.1f} s, no pass running{speed}"
    return (f"{name}: pass {window.index} running since t = {window.t_start_s:.1f} s, "
            f"data to t = {end_s:.1f} s{speed}")


class Terminal:
    """The lines on stderr; quiet says nothing but errors."""

    def __init__(self, quiet: bool = False, stream=None) -> None:
        self.quiet = quiet
        self.out = stream or sys.stderr
        self.tty = bool(getattr(self.out, "isatty", lambda: False)())
        self._live = False

    def line(self, text: str) -> None:
        """A line that stays."""
        if self.quiet:
            return
        if self._live:
            self.out.write("\r\x1b[2K")
            self._live = False
        self.out.write(text + "\n")
        self.out.flush()

    def live(self, text: str) -> None:
        """The live line: rewritten in place on a terminal, not written to a log."""
        if self.quiet or not self.tty:
            return
        self.out.write("\r\x1b[2K" + text[:200])
        self.out.flush()
        self._live = True

    def close(self) -> None:
        if self._live:
            self.out.write("\n")
            self.out.flush()
            self._live = False

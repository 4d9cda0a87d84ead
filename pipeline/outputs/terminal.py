"""What ``analyze`` says on the terminal: one line per input, then the run's table.

Per input, as it finishes: its pass counts by status and its worst warning.
At the end: passes by status, the number of warnings and where to read them,
and the path of ``report.html``. The lines are the same whether stderr is a
terminal or a log file (under ``make`` or CI), so progress stays visible.
Standard library and tqdm: the run reaches this module through its package
(``outputs.terminal``) once the inputs have been found and hashed, so it costs
no start-up time.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
from collections import Counter
from collections.abc import Mapping, Sequence

import tqdm

from .units import STATUS_COLORS, STATUS_WORDS, plural, status_counts_text, without_source

#: A warning line naming its passes (:mod:`.warning_lines`).
_PASS = re.compile(r"(?:pass \d+|\d+ passes \([^)]*\)): ")
#: Words of the warnings a reader should see first among a pass's.
_FINDINGS = ("soft zone", "disagree beyond")
#: Where a sentence ends: a full stop, question or exclamation mark before a
#: space (a decimal point or a time's colon is no end).
_SENTENCE_ENDS = (". ", "? ", "! ")


def worst_warning(entry: Mapping[str, object]) -> str:
    """The warning of an input a reader should see first, or empty.

    An input that cannot be read comes first, then a warning bearing on a
    pass's k1 (it names a pass), then any other (a data gap, a masked sample).
    """
    source = str(entry.get("source", ""))
    if entry.get("status") not in (None, "read"):
        return f"cannot be read: {entry.get('reason', '')}"
    warnings = [without_source(str(w), source) for w in entry.get("warnings") or []]  # type: ignore[attr-defined]
    on_pass = [w for w in warnings if _PASS.match(w)]
    # a located finding or a disagreement before a pass's other warnings
    on_pass.sort(key=lambda w: not any(f in w for f in _FINDINGS))
    best = (on_pass or warnings or [""])[0]
    return first_sentence(best)


def first_sentence(text: str) -> str:
    """The first whole sentence of ``text``, and a pointer to the rest when there is more.

    A sentence ends at a full stop (or a question or exclamation mark) before a
    space, outside any parenthesis; clauses after a colon or a semicolon belong
    to it. A warning is never cut inside its first sentence, whatever its length:
    ``at 13:00:34 (t=34.400 s): data end early, ...`` is shown whole.
    """
    depth = 0
    for i, ch in enumerate(text):
        depth += (ch == "(") - (ch == ")")
        if depth == 0 and any(text.startswith(sep, i) for sep in _SENTENCE_ENDS):
            rest = text[i + 2:].strip()
            return text[:i + 1] + (" (the rest in the report)" if rest else "")
    return text


def input_line(i: int, n: int, entry: Mapping[str, object]) -> str:
    """``[2/6] heavy_roller.mcap: 3 passes: 3 ok; 1 warning: pass 3: ...``."""
    source = str(entry.get("source", ""))
    head = f"[{i}/{n}] {source}"
    if entry.get("status") not in (None, "read"):
        return f"{head}: {worst_warning(entry)}"
    counts = entry.get("pass_status") or {}
    line = (f"{head}: {plural(int(entry.get('pass_count', 0) or 0), 'pass')}: "  # type: ignore[call-overload]
            f"{status_counts_text(counts)}")  # type: ignore[arg-type]
    n_warn = len(entry.get("warnings") or [])  # type: ignore[arg-type]
    if n_warn:
        line += f"; {plural(n_warn, 'warning')}, worst: {worst_warning(entry)}"
    return line


def _status_table(counts: Mapping[str, int]) -> list[str]:
    order = [s for s in STATUS_COLORS if counts.get(s)] + sorted(
        s for s in counts if s not in STATUS_COLORS and counts[s])
    width = max((len(s) for s in order), default=0)
    return [f"  {s:<{width}} {counts[s]:>4}  {STATUS_WORDS.get(s, '')}".rstrip() for s in order]


def run_lines(doc: Mapping[str, object], out_dir: str | os.PathLike, n_inputs: int,
              n_resumed: int = 0, interrupted: bool = False) -> list[str]:
    """The end-of-run lines: inputs read, passes by status, warnings, report path."""
    totals: Mapping[str, object] = doc.get("totals", {})  # type: ignore[assignment]
    counts = Counter(totals.get("pass_status") or {})  # type: ignore[arg-type]
    state = "interrupted: " if interrupted else ""
    again = f" ({n_resumed} from an earlier run)" if n_resumed else ""
    lines = [f"{state}{totals.get('read', 0)} of {n_inputs} inputs read{again}, "
             f"{totals.get('failed', 0)} failed, {plural(int(totals.get('passes', 0) or 0), 'pass')}"  # type: ignore[call-overload]
             + (":" if counts else "")]
    lines += _status_table(counts)
    n_warn = len(doc.get("warnings") or [])  # type: ignore[arg-type]
    report = os.path.join(os.fspath(out_dir), "report.html")
    summary = os.path.join(os.fspath(out_dir), "summary.json")
    if n_warn:
        lines.append(f"{plural(n_warn, 'warning')}: read them under 'What needs attention' in "
                     f"{report} (all of them in {summary})")
    else:
        lines.append("no warnings")
    lines.append(f"report: {report}")
    return lines


def not_run_line(not_run: Sequence[str]) -> str:
    return f"not run: {', '.join(not_run)}"


class Progress:
    """The run's lines on stderr: a start line, one line per finished input, the
    end-of-run table. On a terminal a bar naming the input under way stays
    below the lines; elsewhere (make, CI, a log file) the lines alone show the
    progress, each flushed as it is written.

    Parameters
    ----------
    n_inputs : int
        Inputs of the run, resumed ones included.
    out_dir : path-like
    quiet : bool
        Nothing at all is written.
    workers : int or None
        Local worker processes; None on a Dask cluster.
    """

    def __init__(self, n_inputs: int, out_dir, quiet: bool, workers: int | None) -> None:
        self.n, self.out_dir, self.quiet, self.workers = n_inputs, out_dir, quiet, workers
        self.done = 0
        self.pending: list[str] = []
        self.bar = None
        if not quiet and sys.stderr.isatty():
            cols, rows = shutil.get_terminal_size((100, 24))
            # a terminal reporting 0 rows would make tqdm hide the bar
            self.bar = tqdm.tqdm(total=n_inputs, unit="file", file=sys.stderr, ncols=cols or 100,
                            nrows=rows or 24)

    def _write(self, line: str) -> None:
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.write(line, file=sys.stderr)
        else:
            sys.stderr.write(line + "\n")
            sys.stderr.flush()

    def _describe(self, refresh: bool = False) -> None:
        if self.bar is None:
            return
        if not self.pending:
            text = "all finished"
        elif self.workers == 1:
            text = self.pending[0]  # the one under way
        else:
            text = f"{len(self.pending)} to finish"
        self.bar.set_description(text, refresh=refresh)

    def start(self, todo: Sequence[str], n_resumed: int) -> None:
        """The run starts on the inputs named ``todo`` (file names, in order)."""
        how = ("on a Dask cluster" if self.workers is None else
               f"in {self.workers} worker processes" if self.workers > 1 else "one at a time")
        again = f" ({n_resumed} up to date from an earlier run)" if n_resumed else ""
        self._write(f"analyzing {len(todo)} of {self.n} inputs into {self.out_dir}{again}, "
                    f"{how}; one line as each finishes")
        self.done, self.pending = n_resumed, list(todo)
        if self.bar is not None:
            self.bar.update(n_resumed)
        self._describe(refresh=True)

    def finished(self, entry: Mapping[str, object], name: str, n_passes: int) -> None:
        """An input's outputs are written (``entry``: its summary entry)."""
        self.done += 1
        if name in self.pending:
            self.pending.remove(name)
        self._write(input_line(self.done, self.n, entry))
        if self.bar is not None:
            self._describe()
            self.bar.set_postfix(passes=n_passes, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()

    def end(self, doc: Mapping[str, object], n_resumed: int, interrupted: bool,
            not_run: Sequence[str]) -> None:
        for line in run_lines(doc, self.out_dir, self.n, n_resumed, interrupted):
            self._write(line)
        if interrupted and not_run:
            self._write(not_run_line(not_run))

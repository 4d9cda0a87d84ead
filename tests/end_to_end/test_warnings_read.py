"""The warnings of ``analyze`` over the sample logs as a person reads them:
one count in the terminal, the report, ``summary.json`` and each recording,
and no code path or library message in any of them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import rerun as rr

#: A code location or a library's own words: ``timefit.py:255``, ``pipeline/``,
#: numpy's ``overflow encountered in exp``, a warning class, a traceback.
LEAK = re.compile(r"\.py\b|\.py:\d+|pipeline/|site-packages|numpy/|scipy/|encountered in|"
                  r"RuntimeWarning|UserWarning|Traceback|ValueError|operands could not")


def _doc(path: Path) -> str:
    chunks = rr.chunk.RrdReader(str(path)).stream().filter(
        content="/warnings", is_static=True).to_chunks()
    (text,) = [v[0] for c in chunks for v in c.to_record_batch().to_pydict()[
        "TextDocument:text"]]
    return text


def test_warning_counts_agree_across_terminal_report_summary_and_recordings(serial_run):
    out, proc = serial_run
    doc = json.loads((out / "summary.json").read_text())
    total = len(doc["warnings"])
    # one line per cause of each read input, one for each input that cannot be read
    failed = sum(e["status"] != "read" for e in doc["inputs"])
    assert total == sum(len(e["warnings"]) for e in doc["inputs"]) + failed > failed
    assert f"{total} warnings: read them" in proc.stderr, proc.stderr[-2000:]
    page = (out / "report.html").read_text()
    assert re.search(rf"What needs attention: [^<]*\b{total} warnings<", page)
    for e in doc["inputs"]:
        if e["status"] != "read":
            continue
        n = len(e["warnings"])
        line = next(ln for ln in proc.stderr.splitlines() if f"] {e['source']}:" in ln)
        assert (f"; {n} warning" in line) == (n > 0), line
        if n:
            assert re.search(rf"; {n} warnings?, worst:", line), line
            assert _doc(out / e["rrd"]).startswith(f"**{n} warning"), e["source"]
            assert f"Warnings ({n}, one per cause)" in page, e["source"]


def test_no_code_path_or_library_message_in_any_warning(serial_run):
    out, proc = serial_run
    doc = json.loads((out / "summary.json").read_text())
    told = list(doc["warnings"])
    for e in doc["inputs"]:
        told += e["warnings"] + list(e.get("warnings_detail") or [])
    assert told
    for w in told:
        assert not LEAK.search(w), w
    page = (out / "report.html").read_text()
    shown = re.findall(r'<li class="warn">(.*?)</li>', page, flags=re.S)
    assert shown
    for w in shown:
        assert not LEAK.search(w), w
    for line in proc.stderr.splitlines():
        if "warning" in line and "garbage.mcap" not in line:
            assert not LEAK.search(line), line

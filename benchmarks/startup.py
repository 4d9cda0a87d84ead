"""Start-up: from the command to the first byte of the log read.

``analyze`` runs in a child under ``python -X importtime`` with an audit hook
(:func:`sys.addaudithook`) that notes the wall-clock time of the first
``open`` of the log; the parent notes the time just before starting the
child, and stops it once the log is opened. The modules imported before that moment are read from the
``-X importtime`` lines printed before the hook's line.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

MARK = "FIRST-READ "
#: The child: the hook, then the command line as ``python -m pipeline`` would run it.
_CHILD = (
    "import os, sys, time\n"
    "log = os.path.abspath(sys.argv[1])\n"
    "seen = []\n"
    "def hook(event, args):\n"
    "    if event == 'open' and not seen and isinstance(args[0], (str, bytes, os.PathLike))\\\n"
    "            and os.path.abspath(os.fsdecode(args[0])) == log:\n"
    "        seen.append(1)\n"
    f"        sys.stderr.write('{MARK}%r\\n' % time.time())\n"
    "sys.addaudithook(hook)\n"
    "import runpy\n"
    "sys.argv = ['pipeline', 'analyze', *sys.argv[1:]]\n"
    "runpy.run_module('pipeline', run_name='__main__', alter_sys=True)\n"
)


def first_read(log: str, out_dir: str, extra: tuple[str, ...] = ("--quiet",)) -> dict:
    """Seconds from starting ``python -m pipeline analyze log`` to its first read of ``log``.

    Returns
    -------
    dict
        ``first_read_s``; ``imports_before_s`` (the top-level ``-X importtime``
        cumulative times before the read, s) and ``top_imports`` (the five
        largest, ``(module, s)``). The child is stopped once it has read.
    """
    cmd = [sys.executable, "-X", "importtime", "-c", _CHILD, log, "--out", out_dir, *extra]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    t0 = time.time()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         env=env)
    t_read = None
    top: list[tuple[str, float]] = []
    tail: list[str] = []
    try:
        for line in p.stderr:
            tail = (tail + [line])[-20:]
            if line.startswith(MARK):
                t_read = float(line[len(MARK):])
                break
            parts = line.split("|")
            if line.startswith("import time:") and len(parts) == 3:
                cum, name = parts[1].strip(), parts[2]
                # a top-level import: one space after the bar, no indentation
                if cum.isdigit() and name.startswith(" ") and not name.startswith("  "):
                    top.append((name.strip(), int(cum) / 1e6))
    finally:
        p.kill()  # the rest of the analysis is not what this measures
        p.wait()
    if t_read is None:
        raise RuntimeError(f"the log was never opened: {''.join(tail)}")
    top.sort(key=lambda kv: -kv[1])
    return {"first_read_s": t_read - t0, "imports_before_s": sum(s for _, s in top),
            "top_imports": top[:5]}


if __name__ == "__main__":
    import json
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        print(json.dumps(first_read(sys.argv[1], tmp), indent=1))

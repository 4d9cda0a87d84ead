"""Fuzz the machine-file reader: ``python tests/fuzz/fuzz_machine_toml.py -max_total_time=600``.

Bytes become ``log.machine.toml`` beside a small valid CSV export: as they
are, or (when the first byte is ``V``) as the paper machine with some keys
set to values the fuzzer picks (zero, negative, tiny, huge, non-finite, a
misprinted ``m23``, any double). The file is parsed with
:func:`read_machine_toml` (fast, so most inputs are tried); when it holds a
machine, that machine must be physical and plausible (a chassis mass and
pitch inertia > 0, every key in its range), and the CSV is read with
:func:`pipeline.io.read`, finding the file beside the log and then naming it
as ``--machine FILE``, as in a run. A bad file raises the same error either
way. See ``fuzz_common``.
"""

from __future__ import annotations

import atheris
import fuzz_common
import seeds

from pipeline.io.csv.writer import write_csv
from pipeline.io.machine_file import read_machine_toml
from pipeline.model import Machine
from pipeline.model.machine_checks import PLAUSIBLE

_READY: set = set()
KEYS = sorted({*PLAUSIBLE, "m1_kg_tol", "c2_ns_per_m_tol", "drum_gain_tol"})
ODD = (0.0, -1.0, 1e-300, 1e300, 1e4, 1e6, float("inf"), float("nan"), -0.0, 1e-3, 5e4)


def _valued(data: bytes) -> bytes:
    """The paper machine's file with fuzzer-chosen values for some keys."""
    fdp = atheris.FuzzedDataProvider(data[1:])
    values = Machine.paper().to_mapping()
    for _ in range(fdp.ConsumeIntInRange(1, 6)):
        key = fdp.PickValueInList(KEYS)
        v = fdp.PickValueInList(list(ODD)) if fdp.ConsumeBool() else fdp.ConsumeFloat()
        values[key] = repr(v)
    lines = ["[machine]"] + [f"{k} = {v!r}" if k == "machine_id" else f'{k} = "{v}"'
                             for k, v in values.items()]
    return ("\n".join(lines) + "\n").encode()


def _physical(m: Machine) -> None:
    assert m.m2_kg - m.m23_kgm / m.b_m > 0, m
    assert m.m3_kgm2 - m.m23_kgm * m.b_m > 0, m
    for key, (lo, hi) in PLAUSIBLE.items():
        v = getattr(m, key)
        assert v != v or lo <= v <= hi, (key, v)  # NaN: not declared


def one_input(scratch, data: bytes) -> None:
    log = scratch / "log.csv"
    if scratch not in _READY:
        write_csv(log, seeds.small_recording(duration_s=0.05), machine_file=False)
        _READY.add(scratch)
    toml = scratch / "log.machine.toml"
    toml.write_bytes(_valued(data) if data[:1] == b"V" else data)
    machine = read_machine_toml(toml)
    _physical(machine)
    for rec in (fuzz_common.read_quiet(log), fuzz_common.read_quiet(log, str(toml))):
        assert rec.machine == machine, (rec.machine, machine)


if __name__ == "__main__":
    fuzz_common.run("machine_toml", seeds.machine_seeds, one_input)

"""Property: whatever is done to a log's bytes, reading it raises only the project's
errors, and a file cut short yields a prefix of the full data."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pipeline.io as pio
from pipeline.errors import PipelineError
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import MachineError

from .conftest import make_recording
from .test_mcap_damage import assert_prefix


class Logs(dict):
    """Full logs by encoding: (bytes, recording); a short repr for hypothesis reports."""

    def __repr__(self) -> str:
        return f"Logs({sorted(self)})"


@pytest.fixture(scope="module")
def log_bytes(tmp_path_factory):
    out = Logs()
    for enc, comp in (("protobuf", "zstd"), ("json", "lz4")):
        path = tmp_path_factory.mktemp("p") / f"{enc}.mcap"
        write_mcap(path, make_recording(duration_s=1.0, nan_at=(9,)), encoding=enc,
                   compression=comp, chunk_size=4096)
        out[enc] = (path.read_bytes(), pio.read(path))
    return out


SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@SETTINGS
@given(enc=st.sampled_from(["protobuf", "json"]), frac=st.floats(0.0, 1.0))
def test_cut_gives_a_prefix(log_bytes, tmp_path, enc, frac):
    data, full = log_bytes[enc]
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:int(frac * len(data))])
    try:
        part = pio.read(path, machine_file="paper")
    except (PipelineError, MachineError):
        return
    assert_prefix(full, part)


@SETTINGS
@given(enc=st.sampled_from(["protobuf", "json"]),
       flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(1, 255)), min_size=1,
                      max_size=8),
       cut=st.floats(0.5, 1.0))
def test_damage_raises_only_project_errors(log_bytes, tmp_path, enc, flips, cut):
    data, _ = log_bytes[enc]
    buf = bytearray(data[:int(cut * len(data))])
    for where, xor in flips:
        if buf:
            buf[min(int(where * len(buf)), len(buf) - 1)] ^= xor
    path = tmp_path / "bad.mcap"
    path.write_bytes(bytes(buf))
    try:
        rec = pio.read(path, machine_file="paper")
    except (PipelineError, MachineError):
        return
    for ch in rec.channels.values():
        assert ch.values.dtype == np.float32 and ch.flags.size == ch.values.size

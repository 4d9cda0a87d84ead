"""The registry's plugin side: a format added with ``register``, the ``format=``
override of content detection, and ``write`` through the registered writers."""

from __future__ import annotations

import dataclasses
import sys
import types

import numpy as np
import pytest

import pipeline.io as pio
from pipeline.errors import InputError, UnknownFormatError
from pipeline.io import registry
from pipeline.io.csv.writer import write_csv
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine
from pipeline.simulate import PassSpec, SensorSpec, simulate_run

from .conftest import make_recording, same_values

T0_NS = 1_780_300_800_000_000_000


@pytest.fixture
def own_registry(monkeypatch):
    """The registry as it is, restored after the test whatever it registers."""
    monkeypatch.setattr(registry, "FORMATS", registry.FORMATS)
    monkeypatch.setattr(registry, "WRITERS", dict(registry.WRITERS))
    return registry


@pytest.fixture(scope="module")
def sim():
    """A short simulated pass: three accelerometers, the speed, pass markers."""
    m = Machine(**{**Machine.paper().__dict__, "c2_ns_per_m": 1e4, "c3_ns_per_m": 1e4})
    spec = PassSpec(2e7, 0.15, 264.0, idle_before_s=0.3, run_up_s=0.5, steady_s=1.0,
                    run_down_s=0.5)
    rec, _ = simulate_run(m, [spec], SensorSpec(), seed=3, t0_ns=T0_NS, tail_idle_s=1.0)
    return rec


def _ticks_module(calls: list) -> types.ModuleType:
    """A reader module of a made-up format: files that start with ``TICKS``."""
    mod = types.ModuleType("ticks_reader")

    def read(path, machine_file=None, input_map=None):
        calls.append(path.name)
        return dataclasses.replace(make_recording(duration_s=0.5), format="ticks")

    mod.read = read
    return mod


def _is_ticks(path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(5) == b"TICKS"


def test_register_adds_a_format_tried_after_the_built_in_ones(own_registry, monkeypatch,
                                                              tmp_path):
    calls: list = []
    monkeypatch.setitem(sys.modules, "ticks_reader", _ticks_module(calls))
    fmt = pio.register(pio.Format("ticks", (".tck",), _is_ticks, "ticks_reader"))
    assert pio.FORMATS[-1] is fmt and [f.name for f in pio.FORMATS] == ["mcap", "csv", "ticks"]
    assert pio.supported() == "mcap (.mcap), csv (.csv), ticks (.tck)"
    path = tmp_path / "run.log"  # found by its content, whatever its suffix
    path.write_bytes(b"TICKS 1 2 3\n")
    assert pio.read(path).format == "ticks" and calls == ["run.log"]
    with pytest.raises(ValueError, match="registered already"):
        pio.register(pio.Format("TICKS", (".tck",), _is_ticks, "ticks_reader"))


def test_the_built_in_formats_are_registered_through_register():
    assert [(f.name, f.suffixes, f.module) for f in registry.FORMATS] == [
        ("mcap", (".mcap",), "pipeline.io.mcap.reader"),
        ("csv", (".csv",), "pipeline.io.csv.reader")]
    with pytest.raises(ValueError, match="'csv' is registered already"):
        registry.register(registry.FORMATS[1])


def test_format_csv_reads_a_csv_and_a_txt_copy_without_detection(own_registry, tmp_path):
    rec = make_recording(duration_s=0.5)
    c = tmp_path / "export.csv"
    write_csv(c, rec, machine_file=False)
    txt = tmp_path / "export.txt"
    txt.write_bytes(c.read_bytes())
    # content detection would raise: the override must not call it
    never = [dataclasses.replace(f, detect=lambda p: pytest.fail(f"detect({p}) called"))
             for f in own_registry.FORMATS]
    own_registry.FORMATS = tuple(never)
    a = pio.read(c, machine_file="paper", format="csv")
    b = pio.read(txt, machine_file="paper", format="CSV")  # a format's name in any case
    assert a.format == b.format == "csv" and b.source == "export.txt"
    for name, ch in a.channels.items():
        assert same_values(b.channels[name].values, ch.values)


def test_format_override_is_obeyed_even_against_the_content(tmp_path):
    c = tmp_path / "export.csv"
    write_csv(c, make_recording(duration_s=0.5), machine_file=False)
    with pytest.raises(InputError, match="not an MCAP file"):
        pio.read(c, machine_file="paper", format="mcap")


def test_an_unknown_format_name_is_refused_naming_the_supported_ones(tmp_path):
    c = tmp_path / "export.csv"
    write_csv(c, make_recording(duration_s=0.5), machine_file=False)
    with pytest.raises(UnknownFormatError) as err:
        pio.read(c, format="segy")
    msg = str(err.value)
    assert "export.csv" in msg and "unknown format 'segy'" in msg
    assert "supported: mcap (.mcap), csv (.csv)" in msg


@pytest.mark.parametrize("fmt, options", [("mcap", {"encoding": "protobuf"}),
                                          ("csv", {"machine_file": False})])
def test_write_dispatches_to_the_writer_of_the_format(tmp_path, sim, fmt, options):
    direct = {"mcap": write_mcap, "csv": write_csv}[fmt]
    want, got = tmp_path / f"direct.{fmt}", tmp_path / f"registry.{fmt}"
    direct(want, sim, **options)
    pio.write(got, sim, format=fmt, **options)
    assert got.read_bytes() == want.read_bytes()
    back = pio.read(got, machine_file="paper")
    assert back.format == fmt and set(back.channels) == set(sim.channels)
    for name, ch in sim.channels.items():
        assert len(back.channels[name]) == len(ch)
        assert same_values(back.channels[name].values, ch.values)
    assert np.array_equal(back.speed.rpm, sim.speed.rpm)
    assert [(m.pass_no, m.event) for m in back.pass_markers] == [
        (m.pass_no, m.event) for m in sim.pass_markers]


def test_write_takes_the_format_from_the_suffix(tmp_path, sim):
    pio.write(tmp_path / "run.mcap", sim)
    pio.write(tmp_path / "run.csv", sim)  # with its machine file beside it, as write_csv does
    assert pio.read(tmp_path / "run.mcap").format == "mcap"
    assert (tmp_path / "run.machine.toml").is_file()
    assert pio.read(tmp_path / "run.csv").format == "csv"


def test_write_refuses_a_format_without_a_writer(tmp_path, sim):
    with pytest.raises(UnknownFormatError, match=r"no writer for format 'segy'; writers: mcap, csv"):
        pio.write(tmp_path / "run.sgy", sim, format="segy")
    with pytest.raises(UnknownFormatError, match=r"no writer for '\.txt' files; writers: mcap, csv"):
        pio.write(tmp_path / "run.txt", sim)
    assert not list(tmp_path.iterdir())


def test_register_writer_adds_a_writer(own_registry, tmp_path, sim):
    seen = []
    pio.register_writer("Ticks", lambda path, rec, **opts: seen.append((path.name, opts)))
    pio.write(tmp_path / "run.tck", sim, format="ticks", step=2)
    assert seen == [("run.tck", {"step": 2})]

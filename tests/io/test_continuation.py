"""A new file that continues a recording the site holds (pipeline.continuation):
joined when the stored files can be read, analysed alone with the reason when not."""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.continuation import join_stored, recording_header
from pipeline.io.atomic import file_sha256
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine
from pipeline.recording import Channel, Recording, SpeedSeries
from pipeline.rotation import Unit

T0_NS = 1_780_300_800_000_000_000
RATE_HZ = 1000.0


def _log(path, t0_s: float, seconds: float, machine_id: str = "r1") -> str:
    n = round(seconds * RATE_HZ)
    ch = Channel("drum_accel", 0.0, RATE_HZ, np.zeros(n, np.float32),
                 np.broadcast_to(np.uint8(0), (n,)))
    rec = Recording(source=path.name, path=str(path), sha256="", format="mcap",
                    t0_ns=T0_NS + round(t0_s * 1e9),
                    machine=dataclasses.replace(Machine.paper(), machine_id=machine_id),
                    machine_source="", channels={"drum_accel": ch},
                    speed=SpeedSeries(np.arange(0.0, seconds, 0.1), np.zeros(round(seconds * 10))))
    write_mcap(path, rec)
    return str(path)


def _unit(*paths: str) -> Unit:
    return Unit(tuple(paths), tuple(file_sha256(p) for p in paths))


def test_a_new_file_that_continues_a_stored_recording_joins_it(tmp_path):
    a0, a1 = _log(tmp_path / "a_0.mcap", 0.0, 5.0), _log(tmp_path / "a_1.mcap", 5.0, 5.0)
    a2 = _log(tmp_path / "a_2.mcap", 10.0, 5.0)
    other = _log(tmp_path / "b_0.mcap", 15.0, 5.0, machine_id="r2")  # right after, another roller
    late = _log(tmp_path / "a_9.mcap", 40.0, 5.0)  # 25 s after: a recording of its own
    stored = _unit(a0, a1)
    header = recording_header(stored.paths)
    assert (header["first_ns"], header["last_ns"]) == (T0_NS, T0_NS + 10 * 10**9)
    units = [stored, _unit(a2), _unit(other), _unit(late)]
    got = join_stored(units, {stored.sha256}, known={stored.sha256: header})
    joined = _unit(a0, a1, a2)
    assert got.units == [joined, _unit(other), _unit(late)]
    assert got.replaced == {0: stored.sha256}
    assert got.continued == [{"source": "a_2.mcap", "recording": "a_0.mcap",
                              "files": ["a_0.mcap", "a_1.mcap", "a_2.mcap"]}]
    assert got.not_continued == []
    assert got.headers[joined.sha256]["last_ns"] == T0_NS + 15 * 10**9


def test_the_stored_files_given_again_with_the_next_one_replace_the_stored_recording(tmp_path):
    a0, a1 = _log(tmp_path / "a_0.mcap", 0.0, 5.0), _log(tmp_path / "a_1.mcap", 5.0, 5.0)
    stored, whole = _unit(a0), _unit(a0, a1)
    got = join_stored([stored, whole], {stored.sha256})
    assert got.units == [whole] and got.replaced == {0: stored.sha256}


def test_a_stored_file_that_is_gone_or_changed_leaves_the_new_file_alone(tmp_path):
    a0, a1 = _log(tmp_path / "a_0.mcap", 0.0, 5.0), _log(tmp_path / "a_1.mcap", 5.0, 5.0)
    stored = _unit(a0)
    header = recording_header(stored.paths)
    moved = tmp_path / "elsewhere.mcap"
    (tmp_path / "a_0.mcap").rename(moved)
    got = join_stored([stored, _unit(a1)], {stored.sha256}, known={stored.sha256: header})
    assert got.units == [stored, _unit(a1)] and got.replaced == {}
    (why,) = got.not_continued
    assert why["source"] == "a_1.mcap" and why["recording"] == "a_0.mcap"
    assert "a_0.mcap at its stored path" in why["reason"] and "not there" in why["reason"]
    assert why["reason"].endswith("analysed alone")
    _log(tmp_path / "a_0.mcap", 0.0, 4.0)  # another file under the stored name
    got = join_stored([stored, _unit(a1)], {stored.sha256}, known={stored.sha256: header})
    assert "another sha256" in got.not_continued[0]["reason"]


def test_a_stored_recording_of_several_files_is_read_again_from_all_of_them(tmp_path):
    from types import SimpleNamespace

    from pipeline.batch_site import site_units
    from pipeline.site import store

    a0, a1 = _log(tmp_path / "a_0.mcap", 0.0, 5.0), _log(tmp_path / "a_1.mcap", 5.0, 5.0)
    stored = _unit(a0, a1)
    out = tmp_path / "out"
    store.write_manifest(out, [{
        "sha256": stored.sha256, "source": "a_0.mcap", "path": a0,
        "files": [{"path": p, "sha256": s} for p, s in zip(stored.paths, stored.sha256s,
                                                           strict=True)],
        "header": recording_header(stored.paths)}], None)
    units, duplicates, joined = site_units(SimpleNamespace(resume=True), out, [])
    assert units == [stored] and duplicates == [] and joined.continued == []
    assert joined.headers[stored.sha256]["last_ns"] == T0_NS + 10 * 10**9

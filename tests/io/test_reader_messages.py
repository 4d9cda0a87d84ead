"""Every reader warning names the file, the channel where one applies, and a time.

Where the problem has a time (a message's, a block's, a row's) it is that time;
a problem of the whole log sits at t = 0; where no time exists the message
says ``t unknown`` and gives the byte (or row) where the problem is.
"""

from __future__ import annotations

import json

import pytest
from mcap.writer import Writer

import pipeline.io as pio
from pipeline.io.csv.writer import HEADER
from pipeline.io.mcap import schemas
from pipeline.model import Machine
from pipeline.recording import Recording
from tests.reliability import corpus as cp

FRONT, REAR, DRUM = "/frame/front/accel", "/frame/rear/accel", "/drum/accel"
METADATA = 0x0C


def every_warning_placed(rec: Recording) -> None:
    for w in rec.warnings:
        text = str(w)
        assert text.startswith(rec.source), text
        if w.t_s is None:
            assert "t unknown" in text and ("byte" in text or "row" in text), text
        else:
            assert "t=" in text, text


def find(rec: Recording, *words: str, channel: str | None = None):
    hits = [w for w in rec.warnings if all(x in str(w) for x in words)
            and (channel is None or w.channel == channel)]
    assert hits, "\n".join(str(w) for w in rec.warnings)
    return hits[0]


def write_log(path, *, second_metadata_after: int, drum_schema: str = "roller.AccelBlockV2",
              drum_messages: bool = True, closing_magic: bool = True) -> list[list]:
    """An unchunked JSON log: front channel and speed good, drum under an unknown
    schema, rear missing, a second differing ``roller`` record after message
    ``second_metadata_after``. Returns the messages written."""
    msgs = [m for m in cp.contract_messages() if m[0] != REAR and (drum_messages or m[0] != DRUM)]
    machine = Machine.paper().to_mapping()
    with open(path, "wb") as fh:
        w = Writer(fh, use_chunking=False)
        w.start(profile="", library="test")
        w.add_metadata("roller", {k: str(v) for k, v in machine.items()})
        ids = {}
        names = {FRONT: schemas.ACCEL_BLOCK, DRUM: drum_schema,
                 cp.SPEED_TOPIC: schemas.SPEED_SAMPLE, cp.PASS_TOPIC: schemas.PASS_EVENT}
        for topic, name in names.items():
            sid = w.register_schema(name, "jsonschema", b"{}")
            ids[topic] = w.register_channel(topic, "json", sid)
        for i, (topic, payload, log_time) in enumerate(msgs):
            w.add_message(ids[topic], log_time=log_time, data=json.dumps(payload).encode(),
                          publish_time=log_time, sequence=i)
            if i == second_metadata_after:
                w.add_metadata("roller", {k: str(v * 2 if k == "m1_kg" else v)
                                          for k, v in machine.items()})
        w.finish()
    if not closing_magic:
        data = path.read_bytes()
        path.write_bytes(data[:-8])
    return msgs


def test_mcap_warnings_carry_a_time(tmp_path):
    path = tmp_path / "messy.mcap"
    msgs = write_log(path, second_metadata_after=40, closing_magic=False)
    rec = pio.read(path)
    every_warning_placed(rec)

    def rel(t_ns: int) -> float:
        return (t_ns - rec.t0_ns) / 1e9

    # the second metadata record: its byte, and the time of the message before it
    offset = cp.record_offsets(path.read_bytes(), METADATA)[1][0]
    w = find(rec, "several differing 'roller' metadata records", f"byte {offset}")
    assert w.t_s == pytest.approx(rel(msgs[40][2]), abs=1e-9)
    # the undecodable drum channel: the time of its first message
    first_drum = next(m for m in msgs if m[0] == DRUM)
    w = find(rec, "channel not decodable", "unknown schema 'roller.AccelBlockV2'")
    assert w.channel == DRUM and w.t_s == pytest.approx(rel(first_drum[2]), abs=1e-9)
    assert f"{sum(m[0] == DRUM for m in msgs)} message(s) skipped" in str(w)
    # a channel with no message at all: missing over the whole log, from its start
    w = find(rec, "missing channel: no messages", channel=REAR)
    assert w.t_s == 0.0
    # the damaged tail: the time of the last message read
    w = find(rec, "no closing magic after the footer")
    assert w.t_s == pytest.approx(rel(msgs[-1][2]), abs=1e-9)


def test_mcap_without_any_time_says_t_unknown_and_the_byte(tmp_path):
    """An undecodable channel none of whose messages exists: no time anywhere."""
    path = tmp_path / "no_drum_messages.mcap"
    write_log(path, second_metadata_after=-1, drum_messages=False)
    rec = pio.read(path)
    every_warning_placed(rec)
    w = find(rec, "channel not decodable", "t unknown", "channel record at byte")
    assert w.channel == DRUM and w.t_s is None


def test_csv_warnings_carry_a_time(tmp_path):
    rows = [",".join(h for h in HEADER if h != "vibrator_rpm")]
    for i in range(20):
        t = "abc" if i in (7, 12) else f"{i / 1000:.3f}"
        rows.append(f"{t},1.0,2.0,3.0")
    path = tmp_path / "messy.csv"
    path.write_text("\n".join(rows) + "\nnan,1.0,2.0,3.0")  # last row cut: no line break
    rec = pio.read(path, machine_file="paper")
    every_warning_placed(rec)
    w = find(rec, "2 row(s) without a valid time_s dropped", "data row 8")
    assert w.t_s == pytest.approx(0.006)  # the row before the first untimed one
    w = find(rec, "missing channel: no 'vibrator_rpm' column")
    assert w.t_s == 0.0
    w = find(rec, "last row has no line break", "t unknown", "data row 21")
    assert w.t_s is None

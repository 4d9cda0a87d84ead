"""Small valid logs for the fuzz targets' seed corpora, from the project's writers."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from pipeline.io.csv.writer import write_csv
from pipeline.io.machine_file import machine_toml_text
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine
from pipeline.recording import ACCEL_CHANNELS, Channel, PassMarker, Recording, SpeedSeries

T0_NS = 1_750_000_000_000_000_000


def small_recording(duration_s: float = 0.2, rate_hz: float = 200.0) -> Recording:
    """Three short accelerometer tones (one NaN), a speed ramp, one pass."""
    n = int(round(duration_s * rate_hz))
    t = np.arange(n) / rate_hz
    chans = {}
    for k, name in enumerate(ACCEL_CHANNELS):
        v = (3.0 * np.sin(2 * np.pi * (5 + k) * t)).astype(np.float32)
        f = np.zeros(n, np.uint8)
        if k == 0:
            v[3], f[3] = np.nan, 1
        chans[name] = Channel(name, 0.0, rate_hz, v, f)
    t_sp = np.arange(0.0, duration_s, 0.05)
    return Recording(source="seed", path="seed", sha256="", format="mcap", t0_ns=T0_NS,
                     machine=Machine.paper(), machine_source="seed", channels=chans,
                     speed=SpeedSeries(t_sp, 1000.0 + 100.0 * t_sp),
                     pass_markers=[PassMarker(0.05, 1, "start"), PassMarker(0.15, 1, "end")])


def _zero_chunk_crcs(data: bytes) -> bytes:
    """The same file with each chunk's CRC set to 0 ("not computed"), so that
    mutations inside an uncompressed chunk reach the message decoders."""
    buf = bytearray(data)
    pos = 8
    while pos + 9 <= len(buf):
        op, length = struct.unpack_from("<BQ", buf, pos)
        if op == 0x06 and length >= 28:
            struct.pack_into("<I", buf, pos + 9 + 24, 0)
        if op == 0x0F:
            break
        pos += 9 + length
    return bytes(buf)


def mcap_seeds(work: Path) -> list[bytes]:
    rec = small_recording()
    out = []
    layouts = [("json", "none", True, True), ("json", "none", False, False),
               ("protobuf", "none", True, True), ("protobuf", "none", False, True),
               ("json", "zstd", True, True), ("protobuf", "lz4", True, False)]
    for i, (enc, comp, chunked, summary) in enumerate(layouts):
        p = work / f"seed{i}.mcap"
        write_mcap(p, rec, encoding=enc, compression=comp, chunked=chunked, summary=summary,
                   block_samples=10, chunk_size=1024)
        out.append(_zero_chunk_crcs(p.read_bytes()) if comp == "none" else p.read_bytes())
        p.unlink()
    return out


def csv_seeds(work: Path) -> list[bytes]:
    rec = small_recording(duration_s=0.1)
    p = work / "seed.csv"
    write_csv(p, rec, machine_file=False)
    plain = p.read_bytes()
    p.unlink()
    return [plain, b"\xef\xbb\xbf" + plain.replace(b"\n", b"\r\n")]


def machine_seeds(work: Path) -> list[bytes]:
    text = machine_toml_text(Machine.paper(), header="paper machine")
    damped = text.replace("[machine]", '[machine]\nc2_ns_per_m = "2e4"')
    # value-range cases: the paper's misprinted m23, a negative chassis, a drum in
    # grams, a range and a top speed; and the structured mode's seeds ("V" + bytes)
    misprint = text.replace("m23_kgm = 1000.0", "m23_kgm = 1000000.0")
    chassis = text.replace("m23_kgm = 1000.0", "m23_kgm = 10000.0")
    grams = text.replace("m1_kg = 2000.0", "m1_kg = 2000000.0")
    ranged = text.replace("[machine]", "[machine]\ndrum_range_mps2 = 490.0\nrpm_max = 3000.0")
    return [text.encode(), damped.encode(), misprint.encode(), chassis.encode(),
            grams.encode(), ranged.encode(), b"V" + bytes(range(64)), b"V\xff" * 40]

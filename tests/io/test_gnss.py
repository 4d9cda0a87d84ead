"""GNSS fixes: foxglove.LocationFix in MCAP (JSON, protobuf) and the CSV columns."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader

from pipeline.io.csv.reader import read as read_csv
from pipeline.io.csv.writer import write_csv
from pipeline.io.gnss import GNSS_TOPIC
from pipeline.io.mcap.reader import read as read_mcap
from pipeline.io.mcap.writer import write_mcap
from pipeline.recording import GnssSeries

from .conftest import make_recording

#: Foxglove's published JSON schema LocationFix.json: its required fields.
FOXGLOVE_REQUIRED = {"timestamp", "frame_id", "latitude", "longitude", "altitude",
                     "position_covariance", "position_covariance_type"}


def _fixes(duration_s: float = 3.0, rate_hz: float = 10.0) -> GnssSeries:
    """A fix every 0.1 s walking north-east; fixes 5-7 float (0.4 m), 12-15 lost."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    lat = 48.1 + 1e-6 * np.arange(t.size)
    lon = 11.5 + 2e-6 * np.arange(t.size)
    std = np.full(t.size, 0.02)
    std[5:8] = 0.4
    valid = std < 0.1
    lat[12:16] = np.nan
    lon[12:16] = np.nan
    valid[12:16] = False
    return GnssSeries(t, lat, lon, np.full(t.size, 512.0), std, valid)


def _with_fixes():
    return dataclasses.replace(make_recording(), gnss=_fixes())


@pytest.mark.parametrize("encoding", ["json", "protobuf"])
def test_mcap_fixes_read_back_with_float_and_lost_masked(tmp_path, encoding):
    rec = _with_fixes()
    path = tmp_path / f"g_{encoding}.mcap"
    write_mcap(path, rec, encoding=encoding)
    got = read_mcap(path, machine_file="paper")
    truth = rec.gnss
    written = np.isfinite(truth.latitude_deg)  # a lost fix is not published
    g = got.gnss
    assert g is not None and g.t_s.size == int(written.sum())
    np.testing.assert_allclose(g.t_s + (got.t0_ns - rec.t0_ns) / 1e9, truth.t_s[written],
                               atol=1e-9)
    np.testing.assert_array_equal(g.latitude_deg, truth.latitude_deg[written])
    np.testing.assert_array_equal(g.longitude_deg, truth.longitude_deg[written])
    np.testing.assert_allclose(g.horizontal_std_m, truth.horizontal_std_m[written])
    np.testing.assert_array_equal(g.valid, truth.valid[written])
    text = [str(w) for w in got.warnings if w.channel == GNSS_TOPIC]
    assert any("3 GNSS fix(es) masked" in w and "float" in w and "t=0.50-0.70 s" in w
               for w in text), text
    assert any("fix lost" in w for w in text), text  # 1.1 s to 1.6 s without a fix
    assert all(w.startswith(path.name) for w in text)


def test_json_messages_are_foxglove_location_fix(tmp_path):
    path = tmp_path / "g.mcap"
    write_mcap(path, _with_fixes(), encoding="json")
    with open(path, "rb") as fh:
        msgs = [(s, m) for s, c, m in make_reader(fh).iter_messages(topics=[GNSS_TOPIC])]
    schema, first = msgs[0]
    assert schema.name == "foxglove.LocationFix" and schema.encoding == "jsonschema"
    body = json.loads(first.data)
    assert set(body) == FOXGLOVE_REQUIRED
    assert set(body["timestamp"]) == {"sec", "nsec"} and len(body["position_covariance"]) == 9
    assert body["position_covariance_type"] == 2  # DIAGONAL_KNOWN
    published = json.loads(schema.data)
    assert set(published["required"]) == FOXGLOVE_REQUIRED


def test_protobuf_messages_decode_with_foxglove_classes(tmp_path):
    from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix

    path = tmp_path / "g.mcap"
    rec = _with_fixes()
    write_mcap(path, rec, encoding="protobuf")
    with open(path, "rb") as fh:
        msgs = [(s, m) for s, c, m in make_reader(fh).iter_messages(topics=[GNSS_TOPIC])]
    schema, first = msgs[0]
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    assert "foxglove/LocationFix.proto" in [f.name for f in fds.file]
    fix = LocationFix.FromString(first.data)
    assert fix.latitude == rec.gnss.latitude_deg[0]
    assert fix.timestamp.seconds * 10**9 + fix.timestamp.nanos == rec.t0_ns
    assert fix.position_covariance[0] == pytest.approx(0.02**2)


def test_csv_columns_round_trip_with_gga_codes(tmp_path):
    rec = dataclasses.replace(_with_fixes(), source="g.csv")
    path = tmp_path / "g.csv"
    write_csv(path, rec)
    header = path.read_text().splitlines()[0].split(",")
    assert header[-3:] == ["latitude_deg", "longitude_deg", "gnss_quality"]
    got = read_csv(path)
    g = got.gnss
    assert g is not None and g.t_s.size == rec.gnss.t_s.size
    np.testing.assert_array_equal(g.latitude_deg, rec.gnss.latitude_deg)
    np.testing.assert_array_equal(g.valid, rec.gnss.valid)
    text = [str(w) for w in got.warnings if w.channel == "gnss_quality"]
    assert any("gnss_quality 5 (RTK float)" in w for w in text), text
    assert any("lost fix" in w and "t=1.20-1.50 s" in w for w in text), text


def test_log_without_position_has_no_gnss(tmp_path):
    path = tmp_path / "plain.mcap"
    write_mcap(path, make_recording())
    assert read_mcap(path, machine_file="paper").gnss is None

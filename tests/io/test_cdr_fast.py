"""The batched ROS 2 CDR reader against mcap-ros2-support's own decoder."""

from __future__ import annotations

import numpy as np
import pytest
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

import pipeline.io as pio
from pipeline.io.mcap.cdr_fast import FastCdr, Unsupported

from ..foreign_logs import IMU_SCHEMA, PROFILES, _imu, write_ros2
from .conftest import make_recording

NAME = "sensor_msgs/msg/Imu"


def _payloads(frames):
    encode = serialize_dynamic(NAME, IMU_SCHEMA)[NAME]
    out = []
    for i, frame in enumerate(frames):
        msg = _imu(1_781_690_000_000_000_000 + i * 1_000_001, 9.80665 + 0.25 * i)
        msg["header"]["frame_id"] = frame
        msg["linear_acceleration"]["x"] = -1.5 * i
        out.append(encode(msg))
    return out


def test_fields_and_stamps_equal_the_decoders():
    payloads = _payloads(["imu", "imu", "drum_imu_left", "", "imu"])
    decode = generate_dynamic(NAME, IMU_SCHEMA)[NAME]
    got = FastCdr(NAME, IMU_SCHEMA, ["linear_acceleration.z", "linear_acceleration.x",
                                     "header.stamp"]).extract(payloads)
    for k, data in enumerate(payloads):
        ref = decode(data)
        assert got["linear_acceleration.z"][k] == ref.linear_acceleration.z
        assert got["linear_acceleration.x"][k] == ref.linear_acceleration.x
        assert got["header.stamp"][k] == ref.header.stamp.sec * 10**9 + ref.header.stamp.nanosec
    assert got["header.stamp"].dtype == np.int64


def test_fields_inside_arrays_are_not_read_this_way():
    with pytest.raises(Unsupported):
        FastCdr(NAME, IMU_SCHEMA, ["orientation_covariance"]).extract(_payloads(["imu"]))


def test_a_disagreeing_batch_falls_back_to_the_decoder(tmp_path, monkeypatch):
    rec = make_recording(duration_s=0.5, markers=False)
    p = tmp_path / "bag.mcap"
    write_ros2(p, rec)
    good = pio.read(p, input_file=PROFILES["ros2_imu"])

    def wrong(self, payloads):
        return {path: np.zeros(len(payloads), np.int64 if "stamp" in path else np.float64)
                for path in self.paths}

    monkeypatch.setattr(FastCdr, "extract", wrong)
    back = pio.read(p, input_file=PROFILES["ros2_imu"])
    for name, ch in good.channels.items():
        np.testing.assert_array_equal(back.channels[name].values, ch.values)
        assert back.channels[name].t0_s == ch.t0_s

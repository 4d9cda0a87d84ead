"""Foreign loggers' files made from a simulated log with known ``k1``.

The simulator's recording (contract units: m/s^2 without gravity, up
positive; rpm) is re-encoded as a ROS 2 bag (``mcap-ros2-support``'s writer:
``sensor_msgs/msg/Imu`` per sample, gravity included, ``std_msgs/msg/Float64``
for the speed), a generic JSON logger's MCAP (one message per sample, the
vendor's own topics and field names, times in microseconds) and a European
DAQ export (``;``-separated, decimal commas, accelerations in g, a preamble).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.writer import Writer as McapWriter

from pipeline.model.machine import G_MPS2

REPO = Path(__file__).resolve().parents[1]
#: The documented profiles (docs/input_mapping.md).
PROFILES = {name: REPO / "docs" / "profiles" / f"{name}.toml"
            for name in ("ros2_imu", "vendor_json", "daq_semicolon")}

IMU_SCHEMA = """\
std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z"""
FLOAT64_SCHEMA = "float64 data"
#: The ROS 2 profile's topics, by contract channel.
ROS2_TOPICS = {"drum_accel": "/imu/drum", "frame_front_accel": "/imu/frame_front",
               "frame_rear_accel": "/imu/frame_rear"}
ROS2_RPM_TOPIC = "/vibrator/rpm"
VENDOR_TOPICS = {"drum_accel": "/sensors/bandage", "frame_front_accel": "/sensors/frame_vorn",
                 "frame_rear_accel": "/sensors/frame_hinten"}
VENDOR_RPM_TOPIC = "/sensors/erreger"
DAQ_COLUMNS = {"drum_accel": "Bandage [g]", "frame_front_accel": "Rahmen vorn [g]",
               "frame_rear_accel": "Rahmen hinten [g]"}


def _samples(rec, name):
    ch = rec.channels[name]
    t_ns = rec.t0_ns + np.round((ch.t0_s + np.arange(len(ch)) / ch.rate_hz) * 1e9).astype(np.int64)
    return t_ns, np.asarray(ch.values, np.float64)


def _speed(rec):
    return rec.t0_ns + np.round(rec.speed.t_s * 1e9).astype(np.int64), rec.speed.rpm


def _imu(t_ns: int, z_mps2: float) -> dict:
    return {"header": {"stamp": {"sec": int(t_ns // 1_000_000_000),
                                 "nanosec": int(t_ns % 1_000_000_000)}, "frame_id": "imu"},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            "orientation_covariance": [-1.0] + [0.0] * 8,
            "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.0},
            "angular_velocity_covariance": [0.0] * 9,
            "linear_acceleration": {"x": 0.0, "y": 0.0, "z": z_mps2},
            "linear_acceleration_covariance": [0.0] * 9}


def write_ros2(path: Path, rec, topics=None, metadata=True, extra_metadata=None) -> None:
    """A ROS 2 bag: one ``sensor_msgs/msg/Imu`` per sample, z up, gravity included;
    the machine in a ``roller`` record (with ``extra_metadata`` keys) if ``metadata``."""
    from mcap_ros2.writer import Writer

    topics = ROS2_TOPICS if topics is None else topics
    with open(path, "wb") as fh:
        w = Writer(fh)
        imu = w.register_msgdef("sensor_msgs/msg/Imu", IMU_SCHEMA)
        f64 = w.register_msgdef("std_msgs/msg/Float64", FLOAT64_SCHEMA)
        if metadata:
            w.add_metadata("roller", {k: str(v) for k, v in rec.machine.to_mapping().items()}
                           | (extra_metadata or {}))
        streams = []
        for name, topic in topics.items():
            t_ns, v = _samples(rec, name)
            streams += [(int(t), topic, imu, _imu(int(t), float(a) + G_MPS2))
                        for t, a in zip(t_ns, v, strict=True)]
        t_sp, rpm = _speed(rec)
        streams += [(int(t), ROS2_RPM_TOPIC, f64, {"data": float(r)})
                    for t, r in zip(t_sp, rpm, strict=True)]
        streams.sort(key=lambda s: s[0])
        for t, topic, schema, msg in streams:
            w.write_message(topic, schema, msg, log_time=t, publish_time=t)
        w.finish()


#: The vendor's topic of the eccentric's reference-mark switch (one message per edge).
VENDOR_PULSE_TOPIC = "/sensors/nullmarke"
PULSE_MARK_SCHEMA = json.dumps({"type": "object", "properties": {
    "ts_us": {"type": "integer"}, "kontakt": {"type": "integer"}}}).encode()


def _pulse_marks(rec) -> list[tuple[int, dict]]:
    """The vendor's switch: closing at each phase pulse, opening half-way to the next."""
    t_p = rec.t0_ns + np.round(np.asarray(rec.phase_pulse_t_s) * 1e9).astype(np.int64)
    opens = t_p[:-1] + np.diff(t_p) // 2
    return ([(int(t), {"ts_us": int(t // 1000), "kontakt": 1}) for t in t_p]
            + [(int(t), {"ts_us": int(t // 1000), "kontakt": 0}) for t in opens])


def write_vendor_json(path: Path, rec) -> None:
    """A generic JSON logger's MCAP: one message per sample, its own names, time in us;
    the recording's phase pulses, if any, on :data:`VENDOR_PULSE_TOPIC` as switch
    edges (``{"ts_us", "kontakt"}``: 1 closing at the mark, 0 opening half a
    revolution later)."""
    with open(path, "wb") as fh:
        w = McapWriter(fh)
        w.start(profile="", library="vendor-logger 3.2")
        acc = w.register_schema("vendor.Acc", "jsonschema", json.dumps(
            {"type": "object", "properties": {"ts_us": {"type": "integer"},
                                              "acc": {"type": "object"}}}).encode())
        drz = w.register_schema("vendor.Drehzahl", "jsonschema", json.dumps(
            {"type": "object", "properties": {"ts_us": {"type": "integer"},
                                              "u_min": {"type": "number"}}}).encode())
        chans = {topic: w.register_channel(topic, "json", acc) for topic in VENDOR_TOPICS.values()}
        rpm_ch = w.register_channel(VENDOR_RPM_TOPIC, "json", drz)
        w.add_metadata("roller", {k: str(v) for k, v in rec.machine.to_mapping().items()})
        streams = []
        for name, topic in VENDOR_TOPICS.items():
            t_ns, v = _samples(rec, name)
            # the vendor logs z down, in g, with gravity: -1 g at rest
            streams += [(int(t), chans[topic], {"ts_us": int(t // 1000),
                                                "acc": {"z": round(-(a / G_MPS2) - 1.0, 7)}})
                        for t, a in zip(t_ns, v, strict=True)]
        t_sp, rpm = _speed(rec)
        streams += [(int(t), rpm_ch, {"ts_us": int(t // 1000), "u_min": float(r)})
                    for t, r in zip(t_sp, rpm, strict=True)]
        if rec.phase_pulse_t_s is not None:
            mark_ch = w.register_channel(VENDOR_PULSE_TOPIC, "json", w.register_schema(
                "vendor.Nullmarke", "jsonschema", PULSE_MARK_SCHEMA))
            streams += [(t, mark_ch, msg) for t, msg in _pulse_marks(rec)]
        streams.sort(key=lambda s: s[0])
        for t, ch, msg in streams:
            w.add_message(ch, log_time=t, publish_time=t, data=json.dumps(msg).encode())
        w.finish()


def write_daq_csv(path: Path, rec) -> None:
    """A European DAQ export: preamble, ``;``, decimal commas, units in brackets, g."""
    names = list(DAQ_COLUMNS)
    t = np.round(np.arange(len(rec.channels["drum_accel"])) / rec.channels["drum_accel"].rate_hz, 6)
    cols = [np.char.replace(np.char.mod("%.6f", t), ".", ",")]
    for name in names:
        g = np.asarray(rec.channels[name].values, np.float64) / G_MPS2
        cols.append(np.char.replace(np.char.mod("%.7f", g), ".", ","))
    rpm_col = np.full(t.size, "", dtype=object)
    idx = np.clip(np.round(rec.speed.t_s * rec.channels["drum_accel"].rate_hz).astype(int),
                  0, t.size - 1)
    rpm_col[idx] = [f"{r:.0f}" for r in rec.speed.rpm]
    cols.append(rpm_col.astype(str))
    lines = ["Messsystem;QuantumX MX840B", "Datum;17.12.2026", "",
             "Zeit [s];" + ";".join(DAQ_COLUMNS[n] for n in names) + ";Erregerdrehzahl [1/min]"]
    lines += [";".join(row) for row in zip(*cols, strict=True)]
    path.write_text("\r\n".join(lines) + "\r\n", encoding="utf-8")

"""Foxglove's ``foxglove.LocationFix`` schema, as Foxglove publishes it.

- protobuf: the ``FileDescriptorSet`` of ``foxglove/LocationFix.proto`` and
  its imports, from the ``foxglove-schemas-protobuf`` package's descriptors
  (the same bytes Foxglove's own writers put in an MCAP schema record);
- JSON: the fields of Foxglove's published JSON schema ``LocationFix.json``
  (``timestamp`` as ``{"sec", "nsec"}``, ``position_covariance`` nine numbers
  m^2 East-North-Up row-major, ``position_covariance_type`` 0-3).

Readers never use these: they decode with the schema found in the file.
Writers and tests do (the registry loads the MCAP writer, and with it this
module's protobuf classes, only when a file is written).
"""

from __future__ import annotations

import json
from functools import cache

from foxglove_schemas_protobuf import LocationFix_pb2 as location_fix_pb2
from google.protobuf import descriptor_pb2

LOCATION_FIX = "foxglove.LocationFix"
#: ``position_covariance_type`` values (Foxglove's ``PositionCovarianceType``).
COVARIANCE_UNKNOWN, COVARIANCE_APPROXIMATED, COVARIANCE_DIAGONAL_KNOWN, COVARIANCE_KNOWN = range(4)

_NUMBER = {"type": "number"}
_TIME = {"type": "object", "title": "time",
         "properties": {"sec": {"type": "integer", "minimum": 0},
                        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
         "description": "Timestamp of the message"}

JSON_SCHEMA: dict = {
    "title": LOCATION_FIX,
    "description": "A navigation satellite fix for any Global Navigation Satellite System",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "frame_id": {"type": "string", "description": "Frame for the sensor. Latitude and "
                     "longitude readings are at the origin of the frame."},
        "latitude": {**_NUMBER, "description": "Latitude in degrees"},
        "longitude": {**_NUMBER, "description": "Longitude in degrees"},
        "altitude": {**_NUMBER, "description": "Altitude in meters"},
        "position_covariance": {
            "type": "array", "items": _NUMBER, "minItems": 9, "maxItems": 9,
            "description": "Position covariance (m^2) defined relative to a tangential plane "
                           "through the reported position. The components are East, North, "
                           "and Up (ENU), in row-major order."},
        "position_covariance_type": {
            "title": "foxglove.PositionCovarianceType",
            "description": "If `position_covariance` is available, `position_covariance_type` "
                           "must be set to indicate the type of covariance.",
            "oneOf": [{"title": t, "const": i} for i, t in enumerate(
                ("UNKNOWN", "APPROXIMATED", "DIAGONAL_KNOWN", "KNOWN"))]},
        "heading": {**_NUMBER, "description": "Heading (yaw angle), in radians, measured "
                    "clockwise from north"},
        "velocity": {"title": "foxglove.Vector3", "type": "object",
                     "description": "Velocity in local East-North-Up (ENU) frame in m/s",
                     "properties": {k: _NUMBER for k in "xyz"}, "required": ["x", "y", "z"]},
        "color": {"title": "foxglove.Color", "type": "object",
                  "description": "Color used to visualize the location",
                  "properties": {k: _NUMBER for k in "rgba"}, "required": list("rgba")},
        "metadata": {"type": "array", "items": {
            "title": "foxglove.KeyValuePair", "type": "object",
            "properties": {"key": {"type": "string"}, "value": {"type": "string"}},
            "required": ["key", "value"]},
            "description": "Additional user-provided metadata associated with the location "
                           "fix. Keys must be unique."},
    },
    "required": ["timestamp", "frame_id", "latitude", "longitude", "altitude",
                 "position_covariance", "position_covariance_type"],
}


def json_schema_bytes() -> bytes:
    """Schema data of the ``jsonschema`` MCAP schema record (UTF-8 JSON)."""
    return json.dumps(JSON_SCHEMA, separators=(",", ":")).encode()


@cache
def message_class() -> type:
    """The ``foxglove.LocationFix`` protobuf class of ``foxglove-schemas-protobuf``."""
    return location_fix_pb2.LocationFix


@cache
def file_descriptor_set_bytes() -> bytes:
    """Schema data of the ``protobuf`` MCAP schema record: a serialized
    ``FileDescriptorSet`` of ``foxglove/LocationFix.proto`` and its imports,
    dependencies first."""
    fds = descriptor_pb2.FileDescriptorSet()
    seen: set[str] = set()

    def add(fd) -> None:
        if fd.name in seen:
            return
        seen.add(fd.name)
        for dep in fd.dependencies:
            add(dep)
        proto = descriptor_pb2.FileDescriptorProto()
        fd.CopyToProto(proto)
        fds.file.append(proto)

    add(message_class().DESCRIPTOR.file)
    return fds.SerializeToString(deterministic=True)

"""Reading and writing field logs: the format registry, MCAP and CSV, machine files.

``read(path, machine_file=None, input_file=None)`` reads any supported log into a
:class:`~pipeline.recording.Recording`, recognizing the format by content;
logs not written to the contract through an input mapping
(:mod:`pipeline.io.input_map`, ``docs/input_mapping.md``).
"""

from .registry import FORMATS, detect_format, read, supported

__all__ = ["FORMATS", "detect_format", "read", "supported"]

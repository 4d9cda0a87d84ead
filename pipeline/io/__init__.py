"""Reading and writing field logs: the format registry, MCAP and CSV, machine files.

``read(path, machine_file=None, input_file=None)`` reads any supported log into a
:class:`~pipeline.recording.Recording`, recognizing the format by content;
logs not written to the contract through an input mapping
(:mod:`pipeline.io.input_map`, ``docs/input_mapping.md``).

The registry (and with it the readers) loads on first use of one of its
names, so that a submodule such as :mod:`pipeline.io.machine_file` or
:mod:`pipeline.io.atomic` loads without them.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__, submod_attrs={"registry": ["FORMATS", "detect_format", "read", "supported"]})

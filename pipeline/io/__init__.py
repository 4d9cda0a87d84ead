"""Reading and writing field logs: the format registry, MCAP and CSV, machine files.

``read(path, machine_file=None, input_file=None, format=None)`` reads any
supported log into a :class:`~pipeline.recording.Recording`, recognizing the
format by content unless ``format`` names it; ``write(path, recording,
format=None, **options)`` writes one. Logs not written to the contract read
through an input mapping (:mod:`pipeline.io.input_map`, ``docs/input_mapping.md``).

- :mod:`pipeline.io.mcap`: the MCAP reader, header probe, schemas and writer;
- :mod:`pipeline.io.csv`: the CSV dialect, layout, reader and writer;
- here, what both use: the registry, machine files and input mappings, the
  channels' assembly from blocks and their checks (clock, clipping, limits,
  pulses, amplitude, GNSS), rotated files joined, atomic writes.

The registry (and with it the readers) loads on first use of one of its
names, so that a submodule such as :mod:`pipeline.io.machine_file` or
:mod:`pipeline.io.atomic` loads without them.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

"""What ``pipeline.outputs.map`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import cells as cells
from . import columns as columns
from . import files as files
from . import geo as geo
from . import tables as tables

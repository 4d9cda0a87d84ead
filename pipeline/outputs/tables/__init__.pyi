"""What ``pipeline.outputs.tables`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import column_doc as column_doc
from . import columns as columns
from . import passes as passes
from . import summary as summary
from . import track as track

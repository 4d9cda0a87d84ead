"""What ``pipeline.outputs`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import files as files
from . import lanes as lanes
from . import map as map
from . import outdir as outdir
from . import pass_view as pass_view
from . import report as report
from . import rerun as rerun
from . import tables as tables
from . import terminal as terminal
from . import units as units
from . import viewer_data as viewer_data
from . import warning_lines as warning_lines
from . import writer as writer

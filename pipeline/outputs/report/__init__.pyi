"""What ``pipeline.outputs.report`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import canvas as canvas
from . import compaction as compaction
from . import glossary as glossary
from . import map as map
from . import map_curve as map_curve
from . import page as page
from . import response as response
from . import site as site
from . import story as story
from . import summary as summary
from . import tables as tables
from . import track as track

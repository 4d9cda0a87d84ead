"""What ``pipeline.outputs.rerun`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import layout as layout
from . import log as log
from . import map as map
from . import response as response
from . import sink as sink
from . import site as site
from . import spectrogram as spectrogram
from . import track as track

"""What ``pipeline.live`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import open_pass as open_pass
from . import replay as replay
from . import runner as runner
from . import say as say
from . import source as source
from . import state as state
from . import store as store
from . import stream as stream
from . import watch as watch
from .runner import run_live as run_live

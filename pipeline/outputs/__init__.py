"""The run's outputs: tables, report, Rerun recordings, map files, and the
output folder's helpers.

Each submodule loads on first use, as the stub beside this file lists them:
a run reaches its first input before the writer's pyarrow, matplotlib and
Rerun load (``outputs.writer`` at the call site, after ``from .. import outputs``).
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

"""The run's tables and their column definitions: ``passes.*``, ``k1_track.*``,
``summary.json``, and the column table behind their metadata and ``docs/outputs.md``.

Each submodule loads on first use (the stub beside this file), so reaching one
does not load the others' pyarrow."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

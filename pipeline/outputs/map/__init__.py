"""The map outputs: the cells a figure or a recording draws, the site's map
files (``cells.*``, ``cells_ic.csv``), their tables and their column docs.

Each submodule loads on first use (the stub beside this file), so pyarrow and
shapely load only with the map files."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

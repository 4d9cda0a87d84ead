"""The site: every input analysed into one output folder, over days and machines.

- :mod:`.modulus`: the machine-independent soil modulus from ``k1`` (a
  cylinder's line contact on an elastic half-space, Lundberg's formula).
- :mod:`.store`: the Parquet dataset of pass rows and cell passes, partitioned
  by day and machine, that the map of the site is rebuilt from.
- :mod:`.merge`: the site's cells from the store (``duckdb``, in place).
- :mod:`.lots`: ``--lot FILE`` polygons, their statistics over their area and
  the areas to roll again.

See ``docs/site.md``. The names load on first use (``lazy_loader``): a log
without position loads neither duckdb, pyproj nor shapely.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

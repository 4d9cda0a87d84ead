"""The map of a lot: GNSS track, drum footprint, cells, lot statistics.

Pure functions (numpy, scipy, pyproj): the GNSS series and the fit's results
in, a :class:`LotMap` out; the outputs write it. See ``docs/map_method.md``.
"""

# the names load on first use, as the stub beside this file lists them:
# pyproj and shapely load only for a log that has a map
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

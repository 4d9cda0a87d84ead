"""The map of a lot: GNSS track, drum footprint, cells, lot statistics.

Pure functions (numpy, scipy, pyproj): the GNSS series and the fit's results
in, a :class:`LotMap` out; the outputs write it. See ``docs/map_method.md``.
"""

# the names load from their modules on first use (lazy_loader): the outputs
# import the map's modules at their top, and pyproj and shapely load only for
# a log that has a map
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "cells": ["CellPasses"],
        "drum_track": ["DrumTrack"],
        "footprint": ["Grid"],
        "lot_map": ["DEFAULT_CELL_M", "LotMap", "build_lot_map"],
        "spots": ["SpotTests"],
    },
)

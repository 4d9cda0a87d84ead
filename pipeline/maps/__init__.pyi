"""What ``pipeline.maps`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import cells as cells
from . import drum_track as drum_track
from . import footprint as footprint
from . import lot_map as lot_map
from . import projection as projection
from . import spots as spots
from . import stats as stats
from .cells import CellPasses as CellPasses
from .drum_track import DrumTrack as DrumTrack
from .footprint import Grid as Grid
from .lot_map import DEFAULT_CELL_M as DEFAULT_CELL_M
from .lot_map import LotMap as LotMap
from .lot_map import build_lot_map as build_lot_map
from .spots import SpotTests as SpotTests

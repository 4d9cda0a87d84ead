"""What ``pipeline.site`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import build as build
from . import lot_stats as lot_stats
from . import lots as lots
from . import merge as merge
from . import modulus as modulus
from . import store as store
from .modulus import DEFAULT_POISSON as DEFAULT_POISSON
from .modulus import pass_modulus as pass_modulus
from .modulus import plane_modulus_pa as plane_modulus_pa

"""What ``pipeline.segment`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import energy as energy
from . import passes as passes
from . import profile as profile
from . import quality as quality
from .passes import ENERGY_SETTINGS as ENERGY_SETTINGS
from .passes import SPEED_SETTINGS as SPEED_SETTINGS
from .passes import file_end_s as file_end_s
from .passes import split_passes as split_passes
from .profile import ProfileSettings as ProfileSettings
from .quality import pass_quality as pass_quality

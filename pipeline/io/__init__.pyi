"""What ``pipeline.io`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import amplitude as amplitude
from . import assemble as assemble
from . import atomic as atomic
from . import blocklog as blocklog
from . import clip as clip
from . import clock as clock
from . import csv as csv
from . import gnss as gnss
from . import grid as grid
from . import input_map as input_map
from . import join as join
from . import limits as limits
from . import machine_file as machine_file
from . import mcap as mcap
from . import placement as placement
from . import placer as placer
from . import pulses as pulses
from . import refusals as refusals
from . import registry as registry
from . import regular as regular
from . import spot_tests as spot_tests
from . import strict as strict
from . import truth as truth
from .registry import FORMATS as FORMATS
from .registry import Format as Format
from .registry import detect_format as detect_format
from .registry import read as read
from .registry import register as register
from .registry import register_writer as register_writer
from .registry import supported as supported
from .registry import write as write

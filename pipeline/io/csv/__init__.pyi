"""What ``pipeline.io.csv`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import dialect as dialect
from . import layout as layout
from . import reader as reader
from . import writer as writer
from .reader import read as read
from .writer import write_csv as write_csv

"""What ``pipeline.io.mcap`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import cdr_fast as cdr_fast
from . import channels as channels
from . import collect as collect
from . import fast_protobuf as fast_protobuf
from . import fast_protobuf_factory as fast_protobuf_factory
from . import gnss_schema as gnss_schema
from . import mapped as mapped
from . import per_sample as per_sample
from . import probe as probe
from . import reader as reader
from . import scan as scan
from . import schemas as schemas
from . import writer as writer
from .reader import read as read
from .writer import write_mcap as write_mcap

"""The MCAP format: the reader (a forgiving scan of the records, the protobuf,
JSON and ROS 2 CDR decoders, the channels they become), the header probe of
rotated files, the contract's message schemas and the writer.

The names load from their modules on first use (lazy_loader), so that
importing one submodule does not load the others.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

"""The CSV format: a DAQ export's sniffed dialect, its column layout, the
reader and the contract's CSV writer.

The names load from their modules on first use (lazy_loader): the reader's
pandas loads only when a CSV is read.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

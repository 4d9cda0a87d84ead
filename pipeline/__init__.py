"""Field-test analysis of vibratory soil-compactor rollers.

How start-up stays fast: each package lists its submodules and the names it
exposes, as ordinary imports, in the stub beside its ``__init__.py``
(``__init__.pyi``); ``lazy_loader.attach_stub`` reads that stub so that each
loads on first use, and a type checker reads the same file. A module that
needs another only later reaches it through its package at the call site
(``from . import outputs``, then ``outputs.writer.finish_input(...)``); the
third-party modules it needs are ordinary imports at its top, except the few
``lazy_loader.load`` proxies of modules that would otherwise load before the
first byte of a log is read (each says why).
"""

import lazy_loader as lazy

__version__ = "0.1.0"

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

"""The per-recording chain, declared once (:mod:`.declared`), and its one runner.

``analyze``, ``live``, the notebook, the benchmarks and the tests run the
same definition through :func:`analyze_file` (a whole recording) or
:func:`analyze_pass` (one pass, as ``live`` does when it closes); the
benchmarks time its stages through :mod:`pipeline.hooks`.
"""

# the names load on first use, as the stub beside this file lists them:
# importing the package costs nothing until a recording reaches it
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

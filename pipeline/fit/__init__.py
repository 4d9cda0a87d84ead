"""The ``k1`` fit per pass, its interval and status, the compaction curve, the
operating advice and the 1-DOF readings."""

# the names load on first use, as the stub beside this file lists them:
# importing the package costs nothing until a stage of it runs
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

"""Passes of a recording (markers, else speed, else drum energy) and their data quality."""

# the names load on first use, as the stub beside this file lists them:
# importing the package costs nothing until a stage of it runs
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

"""The corrected 3-DOF roller model (Bratu), numpy and scipy only.

Every name loads from its module on first use, as the stub beside this file
lists them: the machine, its matrices and the steady-state response need numpy
alone, so every reader gets :class:`Machine` without waiting for scipy; the
modes, the design check and the time response (scipy's eigen-solvers, root
finders and ``scipy.signal``, about a second of imports) load only when one of
their names is first used (``from pipeline.model import natural_modes``).
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

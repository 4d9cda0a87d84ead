"""The results the stages hand on and the outputs draw, apart from both.

Small frozen dataclasses with arrays inside and SI units in their field names:
each stage's result type (:mod:`.segment`, :mod:`.tracking`, :mod:`.spectral`,
:mod:`.fit`), what one input's analysis hands to the outputs (:mod:`.file`,
:mod:`.view`) and the one type of what the analysis has to say about its input
(:mod:`.diagnostic`). Stages and outputs import these modules; these import
neither (numpy, and scipy's interpolation for the tracked phase).
"""

# each module loads on first use, as the stub beside this file lists them
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)

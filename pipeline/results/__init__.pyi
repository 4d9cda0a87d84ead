"""What ``pipeline.results`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import diagnostic as diagnostic
from . import file as file
from . import fit as fit
from . import segment as segment
from . import spectral as spectral
from . import tracking as tracking
from . import view as view

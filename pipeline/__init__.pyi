"""What ``pipeline`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import batch as batch
from . import batch_site as batch_site
from . import chain as chain
from . import cli as cli
from . import continuation as continuation
from . import discovery as discovery
from . import errors as errors
from . import fit as fit
from . import hooks as hooks
from . import io as io
from . import live as live
from . import maps as maps
from . import model as model
from . import numeric as numeric
from . import outlock as outlock
from . import outputs as outputs
from . import pass_pool as pass_pool
from . import recording as recording
from . import results as results
from . import rotation as rotation
from . import segment as segment
from . import simulate as simulate
from . import site as site
from . import spectral as spectral
from . import tracking as tracking

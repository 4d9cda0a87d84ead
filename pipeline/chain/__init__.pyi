"""What ``pipeline.chain`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import declared as declared
from . import read_unit as read_unit
from . import run_units as run_units
from . import runner as runner
from . import steps_file as steps_file
from . import steps_map as steps_map
from . import steps_pass as steps_pass
from . import told as told
from .declared import FILE_STAGES as FILE_STAGES
from .declared import PASS_STAGES as PASS_STAGES
from .declared import REDUCE_STAGES as REDUCE_STAGES
from .declared import Stage as Stage
from .runner import ANALYSIS_FAILED as ANALYSIS_FAILED
from .runner import analyze_file as analyze_file
from .runner import analyze_pass as analyze_pass
from .runner import failed_pass as failed_pass
from .runner import single_threaded_blas as single_threaded_blas

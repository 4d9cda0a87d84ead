"""What ``pipeline.tracking`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import chassis as chassis
from . import demod as demod
from . import drum_frequency as drum_frequency
from . import excitation as excitation
from . import kalman as kalman
from . import lag as lag
from . import lag_below as lag_below
from . import lag_model as lag_model
from . import orders as orders
from . import pulse_phase as pulse_phase
from .chassis import chassis_motion as chassis_motion
from .chassis import displacement_orders as displacement_orders
from .excitation import FileLag as FileLag
from .excitation import PassReadings as PassReadings
from .excitation import file_lag as file_lag
from .excitation import pass_readings as pass_readings
from .excitation import track_excitation as track_excitation
from .excitation import track_pass as track_pass
from .orders import order_amplitudes as order_amplitudes
from .orders import sensor_corrected as sensor_corrected

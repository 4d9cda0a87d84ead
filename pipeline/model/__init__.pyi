"""What ``pipeline.model`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

from . import contact as contact
from . import design as design
from . import drum_filter as drum_filter
from . import machine as machine
from . import machine_checks as machine_checks
from . import machine_lists as machine_lists
from . import matrices as matrices
from . import modes as modes
from . import priors as priors
from . import response as response
from . import sensor_response as sensor_response
from . import time_response as time_response
from . import tolerances as tolerances
from .design import DesignCheck as DesignCheck
from .design import a1_asymptote_m as a1_asymptote_m
from .design import design_check as design_check
from .machine import Machine as Machine
from .machine import MachineError as MachineError
from .matrices import damping_matrix as damping_matrix
from .matrices import deformation_matrix as deformation_matrix
from .matrices import mass_matrix as mass_matrix
from .matrices import sensor_matrix as sensor_matrix
from .matrices import stiffness_matrix as stiffness_matrix
from .modes import Modes as Modes
from .modes import k1_for_omega_n3 as k1_for_omega_n3
from .modes import natural_modes as natural_modes
from .modes import omega_n3 as omega_n3
from .response import SteadyResponse as SteadyResponse
from .response import cramer_amplitudes as cramer_amplitudes
from .response import drum_dynamic_stiffness as drum_dynamic_stiffness
from .response import steady_response as steady_response
from .time_response import ModalStateSpace as ModalStateSpace
from .time_response import TimeResponse as TimeResponse
from .time_response import linear_response as linear_response
from .time_response import modal_state_space as modal_state_space

"""The corrected 3-DOF roller model (Bratu), numpy and scipy only."""

from .design import DesignCheck, a1_asymptote_m, design_check
from .machine import Machine, MachineError
from .matrices import (
    damping_matrix,
    deformation_matrix,
    mass_matrix,
    sensor_matrix,
    stiffness_matrix,
)
from .modes import Modes, k1_for_omega_n3, natural_modes, omega_n3
from .response import SteadyResponse, cramer_amplitudes, drum_dynamic_stiffness, steady_response
from .time_response import ModalStateSpace, TimeResponse, linear_response, modal_state_space

__all__ = [
    "DesignCheck", "Machine", "MachineError", "ModalStateSpace", "Modes", "SteadyResponse",
    "TimeResponse", "a1_asymptote_m", "cramer_amplitudes", "damping_matrix",
    "deformation_matrix", "design_check", "drum_dynamic_stiffness", "k1_for_omega_n3", "linear_response",
    "mass_matrix", "modal_state_space", "natural_modes", "omega_n3", "sensor_matrix",
    "steady_response", "stiffness_matrix",
]

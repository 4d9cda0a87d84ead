"""The corrected 3-DOF roller model (Bratu), numpy and scipy only.

The machine, its matrices and the steady-state response need numpy alone and
load with the package: every reader needs :class:`Machine`, and reading a log
should not wait for scipy. The modes, the design check and the time response
(scipy's eigen-solvers, root finders and ``scipy.signal``, about a second of
imports) load on first use of one of their names, through the module's
``__getattr__`` (PEP 562); ``from pipeline.model import natural_modes`` works
as before.
"""

import importlib

from .machine import Machine, MachineError
from .matrices import (
    damping_matrix,
    deformation_matrix,
    mass_matrix,
    sensor_matrix,
    stiffness_matrix,
)
from .response import SteadyResponse, cramer_amplitudes, drum_dynamic_stiffness, steady_response

#: Public names of the scipy-backed submodules, loaded when first asked for.
_ON_FIRST_USE = {
    "DesignCheck": "design", "a1_asymptote_m": "design", "design_check": "design",
    "Modes": "modes", "k1_for_omega_n3": "modes", "natural_modes": "modes",
    "omega_n3": "modes",
    "ModalStateSpace": "time_response", "TimeResponse": "time_response",
    "linear_response": "time_response", "modal_state_space": "time_response",
}

__all__ = [
    "DesignCheck", "Machine", "MachineError", "ModalStateSpace", "Modes", "SteadyResponse",
    "TimeResponse", "a1_asymptote_m", "cramer_amplitudes", "damping_matrix",
    "deformation_matrix", "design_check", "drum_dynamic_stiffness", "k1_for_omega_n3",
    "linear_response", "mass_matrix", "modal_state_space", "natural_modes", "omega_n3", "sensor_matrix",
    "steady_response", "stiffness_matrix",
]


def __getattr__(name: str):
    if name in _ON_FIRST_USE.values():  # ``pipeline.model.modes`` as an attribute, as before
        return importlib.import_module(f".{name}", __name__)
    sub = _ON_FIRST_USE.get(name)
    if sub is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{sub}", __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

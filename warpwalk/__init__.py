"""warpwalk: batched Featherstone simulation and CMA-ES optimization of a biped walking in liquid.

Public API (SPEC section 9); arrays are float64 numpy, batch dimension first.
"""

from . import runtime  # noqa: F401  (initializes Warp first)
from .dynamics import forward_dynamics, forward_kinematics, inverse_dynamics, mass_matrix
from .errors import UserError
from .liquid import LiquidSchedule, liquid_wrench
from .model import Model, load_character
from .simulate import SimResult, simulate

__version__ = "0.1.0"

__all__ = [
    "LiquidSchedule",
    "Model",
    "SimResult",
    "UserError",
    "forward_dynamics",
    "forward_kinematics",
    "inverse_dynamics",
    "liquid_wrench",
    "load_character",
    "mass_matrix",
    "simulate",
]

"""warpwalk: batched Featherstone simulation and CMA-ES optimization of a biped walking in liquid.

Public API (SPEC section 9); arrays are float64 numpy, batch dimension first.
"""

from . import runtime  # noqa: F401  (initializes Warp first)
from .dynamics import forward_dynamics, forward_kinematics, inverse_dynamics, mass_matrix
from .errors import UserError
from .liquid import LiquidSchedule, liquid_wrench
from .mjcf import export_mjcf
from .model import Model, load_character
from .simulate import SimResult, simulate
from .usd_export import export_usd

__version__ = "0.1.0"

__all__ = [
    "LiquidSchedule",
    "Model",
    "SimResult",
    "export_mjcf",
    "UserError",
    "forward_dynamics",
    "forward_kinematics",
    "export_usd",
    "inverse_dynamics",
    "liquid_wrench",
    "load_character",
    "mass_matrix",
    "simulate",
]

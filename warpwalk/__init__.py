"""warpwalk: batched Featherstone simulation and CMA-ES optimization of a biped walking in liquid.

Public API (SPEC section 9); arrays are float64 numpy, batch dimension first.
"""

from . import runtime  # noqa: F401  (initializes Warp first)
from .balls import BallThrows
from .controller import Controller, load_controller
from .dynamics import forward_dynamics, forward_kinematics, inverse_dynamics, mass_matrix
from .errors import UserError
from .liquid import LiquidSchedule, load_liquid, liquid_wrench
from .mjcf import export_mjcf
from .model import Model, load_character
from .recording import Recording
from .simulate import SimResult, simulate
from .sweep import run_sweep
from .usd_export import export_usd
from .walk import CommandSchedule, WalkResult, run_walks

__version__ = "0.1.0"

__all__ = [
    "BallThrows",
    "CommandSchedule",
    "Controller",
    "LiquidSchedule",
    "Model",
    "Recording",
    "SimResult",
    "UserError",
    "WalkResult",
    "export_mjcf",
    "export_usd",
    "forward_dynamics",
    "forward_kinematics",
    "inverse_dynamics",
    "liquid_wrench",
    "load_character",
    "load_controller",
    "load_liquid",
    "mass_matrix",
    "run_sweep",
    "run_walks",
    "simulate",
]

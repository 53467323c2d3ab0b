"""warpwalk: batched Featherstone simulation and CMA-ES optimization of a biped walking in liquid.

Public API (SPEC section 9); arrays are float64 numpy, batch dimension first.

The names below are imported on first use (PEP 562), so that the command line starts, prints
``--help`` and reports argument errors without loading Warp; the first one loaded initializes
Warp (``warpwalk.runtime``) before its module.
"""

import importlib
import sys
import types

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS = {
    "BallThrows": "balls",
    "CommandSchedule": "walk",
    "Controller": "controller_arrays",
    "LiquidSchedule": "liquid",
    "Model": "model",
    "Recording": "recording",
    "SimResult": "simulate",
    "UserError": "errors",
    "WalkResult": "walk",
    "export_mjcf": "mjcf",
    "export_usd": "usd_export",
    "forward_dynamics": "dynamics",
    "forward_kinematics": "dynamics",
    "inverse_dynamics": "dynamics",
    "liquid_wrench": "liquid",
    "load_character": "model",
    "load_controller": "controller_arrays",
    "load_liquid": "liquid",
    "mass_matrix": "dynamics",
    "run_sweep": "sweep",
    "run_walks": "walk",
    "simulate": "simulate",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'warpwalk' has no attribute {name!r}")
    if module != "errors":
        importlib.import_module(".runtime", __name__)  # initializes Warp first
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *__all__])


class _Package(types.ModuleType):
    """Keeps a public function whose name is also its module's (``simulate``) from being replaced by
    that submodule, which the import system binds on the package when it is first imported."""

    def __setattr__(self, name, value):
        if isinstance(value, types.ModuleType) and _EXPORTS.get(name) == name:
            return  # the submodule stays in sys.modules; the name resolves to the function
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package

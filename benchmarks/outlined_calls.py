"""Functions that clang keeps out of line in the compiled step and walk kernels (Warp CPU).

Warp passes struct arguments by value, so each call of an out-of-line function that takes the model's,
the controller's or the state's arrays copies those structs (1-3 kB each) on the stack. Four such
controller functions (eval_walk_controller, curve, compute_swing_ik, swing_ankle_target) cost the walk
step 15-20 % until they were marked ``@wp.func(inline=True)`` (docs/performance.md). After a change to
the kernels, this lists what the compiler left out of line (needs nm, from binutils):

    python benchmarks/outlined_calls.py

Exit status 1 when some function other than the kernels' entry points is out of line.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import warp as wp

MODULES = ("warpwalk.kernels.step", "warpwalk.kernels.walk")


def build() -> None:
    """Compile (or load from the cache) the step and walk modules by running a tiny walk and simulation."""
    import warpwalk as ww
    from warpwalk.liquid import LiquidSchedule
    from warpwalk.poses import standing_pose
    from warpwalk.walk import CommandSchedule, run_walks

    model = ww.load_character()
    ww.simulate(model, standing_pose(model)[None], steps=1, liquid=LiquidSchedule.make(level=0.5))
    run_walks(model, ww.load_controller(model), duration=0.01, commands=CommandSchedule.make(speed=0.5))


def outlined(module_name: str) -> list[str]:
    """Names of the local functions in the module's compiled object other than its kernels' entry points."""
    module = wp.get_module(module_name)
    block_dims = [block_dim for context, block_dim in module.execs if context is None]  # the loaded CPU builds
    folders = [Path(wp.config.kernel_cache_dir, module.get_module_identifier(b)) for b in block_dims]
    objects = sorted((o for f in folders for o in f.glob("*.o")), key=os.path.getmtime)
    if not objects:
        raise SystemExit(f"outlined_calls: no compiled object for {module_name} in {wp.config.kernel_cache_dir}")
    lines = subprocess.run(["nm", "--demangle", str(objects[-1])], capture_output=True, text=True, check=True).stdout
    names = [line.split(None, 2)[2] for line in lines.splitlines() if line.split()[1:2] == ["t"]]
    return [n.split("(")[0] for n in names if "_cpu_kernel_" not in n]


def main() -> None:
    if shutil.which("nm") is None:
        raise SystemExit("outlined_calls: needs nm (binutils)")
    build()
    found = {name: outlined(name) for name in MODULES}
    for name, funcs in found.items():
        print(f"{name}: {', '.join(funcs) if funcs else 'all inlined'}")
    sys.exit(1 if any(found.values()) else 0)


if __name__ == "__main__":
    main()

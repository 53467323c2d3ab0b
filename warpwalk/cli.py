"""``warpwalk`` command line (SPEC section 9).

Errors in user input are one line on stderr (``warpwalk: error: ...``) with
exit code 2 and no traceback; nothing half-written is left behind.
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import UserError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message):
        raise UserError(message if self.prog == "warpwalk" else f"{self.prog.removeprefix('warpwalk ')}: {message}")


def _cmd_mjcf(args) -> int:
    from .mjcf import export_mjcf
    from .model import load_character

    path = export_mjcf(load_character(args.character), args.path)
    print(f"wrote {path}")
    return 0


def _cmd_walk(args) -> int:
    from .walk_command import format_summary, run_walk_command

    summary = run_walk_command(args)
    print(json.dumps(summary) if args.json else format_summary(summary))
    return 0


def _cmd_optimize(args) -> int:
    from .sweep import run_sweep

    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers: must be >= 1, got {args.workers}")
    summary = run_sweep(args.sweep, args.out, resume=args.resume, workers=args.workers, scheduler=args.scheduler,
                        seed=args.seed, progress=sys.stderr.isatty())  # fmt: skip
    print(json.dumps(summary, indent=1) if args.json else _format_sweep(summary))
    return 0


def _format_sweep(summary: dict) -> str:
    lines = [f"sweep {summary.get('name', '')}: {len(summary.get('runs', []))} runs"]
    for r in summary.get("runs", []):
        lines.append(f"  {r.get('name')}: best fitness {r.get('best')}")
    return "\n".join(lines)


def _cmd_bench(args) -> int:
    from .bench import format_table, run_bench

    result = run_bench(candidates=args.candidates, duration=args.duration, mujoco=not args.no_mujoco)
    print(json.dumps(result, indent=2) if args.json else format_table(result))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="warpwalk",
        description="Batched physics simulation and CMA-ES optimization of a 3D biped walking through liquid "
        "(NVIDIA Warp kernels on the CPU).",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    m = sub.add_parser("mjcf", help="write the character as MuJoCo MJCF", description=(
        "Write the character as MuJoCo MJCF: same body/joint order and qpos/qvel layout as warpwalk, "
        "gravity along -y, ground plane y = 0."))  # fmt: skip
    m.add_argument("path", help="output .xml file")
    m.add_argument("--character", metavar="F", help="character TOML (default: the embedded Cartwheel-3D Bip)")
    m.set_defaults(func=_cmd_mjcf)

    w = sub.add_parser("walk", help="simulate one walk (default controller) and report its metrics", description=(
        "Simulate one walk from a standing start with the default (or given) controller and print its metrics. "
        "Speeds, step width, heading and the liquid's level, density and viscosity are numbers or schedules: "
        "t:value pairs, linear in between, e.g. --level 0:0.2,30:0.8 (0.2 m at 0 s to 0.8 m at 30 s)."))  # fmt: skip
    w.add_argument("--config", metavar="F", help="controller TOML (default: configs/controller/walk.toml)")
    w.add_argument("--params", metavar="F", help="parameter file from a sweep (best/<run>.json)")
    w.add_argument("--character", metavar="F", help="character TOML (default: the embedded Bip)")
    w.add_argument("--speed", default="0.7", metavar="V", help="desired sagittal speed [m/s] or schedule (default 0.7)")
    w.add_argument("--coronal-speed", default="0", metavar="V", help="desired sideways speed [m/s], + = left (default 0)")
    w.add_argument("--step-width", default="0.1", metavar="W", help="step width [m] (default 0.1)")
    w.add_argument("--heading", default="0", metavar="RAD", help="desired heading about the vertical [rad] (default 0)")
    w.add_argument("--level", default="0", metavar="H", help="liquid level above the ground [m] (default 0: no liquid)")
    w.add_argument("--liquid", default="water", metavar="NAME", help="liquid preset (water, sea_water, brine, olive_oil, "
                   "maple_syrup) or a TOML file; --density/--viscosity override it (default water)")  # fmt: skip
    w.add_argument("--density", metavar="RHO", help="liquid density [kg/m^3] or schedule")
    w.add_argument("--viscosity", metavar="MU", help="viscosity ratio to water's or schedule")
    w.add_argument("--duration", default="20", metavar="S", help="simulated seconds (default 20)")
    w.add_argument("--window", type=float, metavar="S", help="measure the mean speed over the last S seconds "
                   "(default: everything after the 2 s warm-up)")  # fmt: skip
    w.add_argument("--balls", type=int, default=0, metavar="N", help="throw N balls at the torso (from 4 s, every 3 s, "
                   "alternately from the left and the front; default 0)")  # fmt: skip
    w.add_argument("--ball-mass", default="5", metavar="KG", help="ball mass [kg] (default 5)")
    w.add_argument("--ball-speed", default="5", metavar="V", help="ball speed [m/s] (default 5)")
    w.add_argument("--usd", metavar="PATH", help="write the walk as a USD animation (.usda, .usdc, .usdz)")
    w.add_argument("--usd-shapes", choices=["implicit", "mesh"], default="implicit",
                   help="USD shapes: implicit prims (default; physics tools) or meshes (Blender keeps their materials)")
    w.add_argument("--fps", type=float, default=60.0, help="frames per second of the USD/plot recording (default 60)")
    w.add_argument("--plot", metavar="PNG", help="write plots of the walk to this PNG")
    w.add_argument("--json", action="store_true", help="print one JSON object (keys: see README)")
    w.set_defaults(func=_cmd_walk)

    o = sub.add_parser("optimize", help="run a CMA-ES sweep", description=(
        "Run a sweep of CMA-ES runs (levels x speeds x weights x seeds), all populations of a generation "
        "evaluated together; checkpoints after every generation, --resume continues after a crash."))  # fmt: skip
    o.add_argument("--sweep", required=True, metavar="F", help="sweep TOML (e.g. configs/sweeps/quick.toml)")
    o.add_argument("--out", required=True, metavar="DIR", help="output directory")
    o.add_argument("--resume", action="store_true", help="continue the sweep in DIR from its checkpoint")
    o.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: CPU cores)")
    o.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address, e.g. tcp://host:8786")
    o.add_argument("--seed", type=int, metavar="S", help="sweep seed (default: the file's)")
    o.add_argument("--json", action="store_true", help="print the summary as JSON")
    o.set_defaults(func=_cmd_optimize)

    b = sub.add_parser("bench", help="measure simulation throughput", description=(
        "Measure candidate-steps per second and real-time factor for batches of N candidates "
        "(passive simulation with ground contact), and MuJoCo rollout on the exported MJCF side by side "
        "when mujoco is installed. Compile/warm-up time is reported separately."))  # fmt: skip
    b.add_argument("--candidates", type=int, nargs="+", metavar="N", default=[1, 16, 256, 1024],
                   help="batch sizes (default: 1 16 256 1024)")  # fmt: skip
    b.add_argument("--duration", type=float, default=0.5, metavar="S",
                   help="simulated seconds per measurement (default: 0.5)")  # fmt: skip
    b.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo comparison")
    b.add_argument("--json", action="store_true", help="print the raw figures as JSON")
    b.set_defaults(func=_cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except UserError as e:
        msg = str(e).splitlines()[0] if str(e) else "invalid input"
        print(f"warpwalk: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("warpwalk: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

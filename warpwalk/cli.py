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
        raise UserError(f"{self.prog}: {message}")


def _cmd_mjcf(args) -> int:
    from .mjcf import export_mjcf
    from .model import load_character

    path = export_mjcf(load_character(args.character), args.path)
    print(f"wrote {path}")
    return 0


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

"""``warpwalk`` command line (SPEC section 9).

Errors in user input are one line on stderr (``warpwalk: error: ...``) with
exit code 2 and no traceback; nothing half-written is left behind.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import UserError
from ..jsonout import dumps
from .bench import PROFILE_CANDIDATES
from .options import options_named


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message):
        raise UserError(message if self.prog == "warpwalk" else f"{self.prog.removeprefix('warpwalk ')}: {message}")


def _cmd_mjcf(args) -> int:
    from ..mjcf import export_mjcf
    from ..model import load_character

    path = export_mjcf(load_character(args.character), args.path)
    print(f"wrote {path}")
    return 0


def _cmd_walk(args) -> int:
    from .walk import format_summary, run_walk_command

    summary = run_walk_command(args)
    print(dumps(summary) if args.json else format_summary(summary))
    return 0


def _cmd_envelope(args) -> int:
    from .envelope import format_envelope, run_envelope_command

    report, cells = run_envelope_command(args)
    print(dumps(report) if args.json else format_envelope(report, cells))
    return 0


def _check_workers(args):
    """The Dask options of a sweep command (``warpwalk.workers.DaskOptions``), after checking --workers."""
    from ..workers import DaskOptions

    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers: must be >= 1, got {args.workers}")
    if not 0 < args.worker_timeout < float("inf"):
        raise UserError(f"--worker-timeout: must be a positive number of seconds, got {args.worker_timeout}")
    return DaskOptions(args.tls_ca, args.tls_cert, args.tls_key, args.worker_timeout)


def _cmd_optimize(args) -> int:
    from ..sweep import run_sweep

    dask = _check_workers(args)
    summary = run_sweep(args.sweep, args.out, resume=args.resume, workers=args.workers, scheduler=args.scheduler,
                        seed=args.seed, progress=sys.stderr.isatty(), scheduler_options=dask)  # fmt: skip
    print(dumps(summary, indent=1) if args.json else _format_sweep(summary, args.out))
    return 0


def _format_sweep(summary: dict, out) -> str:
    """One line per run: its best fitness, what a penalty in it stands for (walking objective) and its
    failed simulations; first the sweep's totals and the warp-lang version."""
    from ..objective import penalty_notes
    from ..replay import load_params

    failed = summary.get("failed_evaluations", 0)
    lines = [f"sweep {summary.get('name', '')}: {len(summary.get('runs', []))} runs, {summary.get('evaluations', 0)} "
             f"evaluations, {failed} failed" + (" (non-finite state; told to CMA-ES as the worst fitness)" if failed else "")
             + f"; warp-lang {summary.get('warp_version')}"]  # fmt: skip
    for r in summary.get("runs", []):
        line = f"  {r.get('name')}: best fitness {r.get('best_fitness')}"
        if r.get("failed"):
            line += f"; {r['failed']} of {r['evaluations']} evaluations failed"
        if r.get("best_file"):
            best = load_params(Path(out) / r["best_file"])
            line += "".join(f"; {n}" for n in penalty_notes(best.cell, best.metrics or {}))
        lines.append(line)
    return "\n".join(lines)


def _cmd_export(args) -> int:
    from .export import format_exports, run_export

    summaries = run_export(args)
    print(dumps(summaries, indent=1) if args.json else format_exports(summaries))
    return 0


def _cmd_plot(args) -> int:
    from .plot import run_plot

    print(f"wrote {run_plot(args.source, args.out)}")
    return 0


def _cmd_combine(args) -> int:
    from ..combine import combine

    s = combine(args.dirs, args.out, weights=args.weights, base=args.base, seed_rules=args.seed_rules)
    grid = f"speeds {', '.join(map(str, s['speeds']))} m/s x levels {', '.join(map(str, s['levels']))} m"
    print(f"wrote {s['out']}: {s['variants']} variants ({grid})")
    return 0


def _cmd_calibrate(args) -> int:
    from ..calibrate import calibrate

    dask = _check_workers(args)
    if args.generations is not None and args.generations < 1:
        raise UserError(f"--generations: must be >= 1, got {args.generations}")
    r = calibrate(args.sweep, args.out, generations=args.generations, resume=args.resume, workers=args.workers,
                  scheduler=args.scheduler, progress=sys.stderr.isatty(), scheduler_options=dask)  # fmt: skip
    print(dumps({k: v for k, v in r.items() if k != "text"}, indent=1) if args.json
          else f"{r['text']}wrote {r['norms_file']}")  # fmt: skip
    return 0


def _weights(text: str) -> tuple[float, float, float]:
    """argparse type of --weights A,B,C."""
    try:
        w = tuple(float(x) for x in text.split(","))
    except ValueError:
        w = ()
    if len(w) != 3:
        raise argparse.ArgumentTypeError(f"expected three numbers A,B,C, got {text!r}")
    return w


def _cmd_bench(args) -> int:
    from ..bench import run_bench
    from .bench import format_table
    from ..limits import require_walk
    from ..profile import WALK_SECONDS

    require_walk(max(args.candidates), args.duration, what="--candidates")
    if args.profile is not None:
        require_walk(args.profile, WALK_SECONDS, what="--profile")
    result = run_bench(candidates=args.candidates, duration=args.duration, mujoco=not args.no_mujoco,
                       threads=args.threads, repeat=args.repeat, drag_model=args.drag_model,
                       profile=args.profile)  # fmt: skip
    if result["load_warning"]:
        print(f"warpwalk bench: warning: {result['load_warning']}", file=sys.stderr)
    print(dumps(result, indent=2) if args.json else format_table(result))
    return 0


def _usd_shapes_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--usd-shapes", choices=["implicit", "mesh"], default="implicit",
                   help="USD shapes: implicit prims (default; physics tools) or meshes (Blender keeps their materials)")


def _sweep_run_options(p: argparse.ArgumentParser, what: str) -> None:
    """--resume, --workers, --scheduler of the commands that run a sweep."""
    p.add_argument("--resume", action="store_true", help=f"continue the {what} in DIR from its checkpoint")
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: CPU cores)")
    p.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address: tls://host:8786 (with the three "
                   "--tls-* files) or tcp://host:8786 (unencrypted: a trusted private network only)")  # fmt: skip
    p.add_argument("--tls-ca", metavar="PEM", help="certificate authority of the Dask cluster's TLS certificates")
    p.add_argument("--tls-cert", metavar="PEM", help="this client's TLS certificate for the Dask scheduler")
    p.add_argument("--tls-key", metavar="PEM", help="the private key of --tls-cert")
    p.add_argument("--worker-timeout", type=float, default=60.0, metavar="S",
                   help="seconds to wait for a Dask worker when the cluster has none (default 60)")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="warpwalk",
        description="Batched physics simulation and CMA-ES optimization of a 3D biped walking through liquid "
        "(NVIDIA Warp kernels on the CPU).",
    )
    p.add_argument("--debug", action="store_true", help="show the Python traceback of an error instead of one line")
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
    w.add_argument("--params", metavar="F", help="parameter file from a sweep (best/<run>.json): walks as the sweep "
                   "did (its controller, warm-up and swing mode; its speed, level, liquid and duration unless given)")
    w.add_argument("--character", metavar="F", help="character TOML (default: the embedded Bip)")
    w.add_argument("--speed", metavar="V", help="desired sagittal speed [m/s] or schedule (default 0.7)")
    w.add_argument("--coronal-speed", default="0", metavar="V", help="desired sideways speed [m/s], + = left (default 0)")
    w.add_argument("--step-width", default="0.1", metavar="W", help="step width [m] (default 0.1)")
    w.add_argument("--heading", default="0", metavar="RAD", help="desired heading about the vertical [rad] (default 0)")
    w.add_argument("--level", metavar="H", help="liquid level above the ground [m] (default 0: no liquid)")
    w.add_argument("--liquid", metavar="NAME", help="liquid preset (water, sea_water, brine, olive_oil, maple_syrup, "
                   "glycerol, honey: Reynolds drag) or a TOML file; --density/--viscosity override it "
                   "(default: the seed's water, 1000 kg/m^3, viscosity ratio 1, seed drag)")  # fmt: skip
    w.add_argument("--density", metavar="RHO", help="liquid density [kg/m^3] or schedule (default: the liquid's)")
    w.add_argument("--viscosity", metavar="MU", help="viscosity or schedule: the ratio to water's with the seed's drag "
                   "model, the dynamic viscosity [Pa s] with reynolds (default: the liquid's)")  # fmt: skip
    w.add_argument("--drag-model", metavar="seed|reynolds", help="seed: the seed's drag C_d x viscosity ratio; reynolds: "
                   "C_d(Re) of each shape (White's correlations) and added mass (default: the liquid's)")  # fmt: skip
    w.add_argument("--duration", metavar="S", help="simulated seconds (default 20)")
    w.add_argument("--window", type=float, metavar="S", help="measure the mean speed over the last S seconds "
                   "(default: everything after the warm-up: the controller's 2 s, or the parameter file's)")  # fmt: skip
    w.add_argument("--balls", type=int, default=0, metavar="N", help="throw N balls at the torso (from 4 s, every 3 s, "
                   "alternately from the left and the front; default 0)")  # fmt: skip
    w.add_argument("--ball-mass", default="5", metavar="KG", help="ball mass [kg] (default 5)")
    w.add_argument("--ball-speed", default="5", metavar="V", help="ball speed [m/s] (default 5)")
    w.add_argument("--usd", metavar="PATH", help="write the walk as a USD animation (.usda, .usdc, .usdz)")
    _usd_shapes_option(w)
    w.add_argument("--fps", type=float, default=60.0, help="frames per second of the USD/plot recording (default 60)")
    w.add_argument("--plot", metavar="PNG", help="write plots of the walk to this PNG (checked before the walk)")
    w.add_argument("--json", action="store_true", help="print one JSON object (keys: see README)")
    w.set_defaults(func=_cmd_walk)

    v = sub.add_parser("envelope", help="map where a controller walks: speeds x levels x liquids", description=(
        "Walk a grid of desired speeds x liquid levels x liquids in one batch, each cell from standing (or, "
        "with --switch-at, starting in water and switched to its liquid over 1 s from that time), and print "
        "per liquid a matrix of the speed error over the last --window seconds and the max stance slip, and "
        "how many cells meet the target: no fall, speed within 2 % (1 % where the viscosity ratio is <= 1.1, "
        "and on land), stance slip < 1 cm in liquid, < 5 mm on land."))  # fmt: skip
    v.add_argument("--speeds", metavar="V,V,...", help="desired sagittal speeds [m/s] (default 0.3,0.5,0.7,1.0)")
    v.add_argument("--levels", metavar="H,H,...", help="liquid levels [m] (default 0,0.25,0.5,0.75,1.0)")
    v.add_argument("--liquids", metavar="L,L,...",
                   help="liquids: preset names (water, sea_water, brine, olive_oil, maple_syrup: the Reynolds drag "
                   "model) or TOML files, and RHO:MU pairs (density [kg/m^3]:viscosity ratio to water's, the seed's "
                   "drag model) (default 1000:1,1025:1.08,1200:1.9,920:3,1100:4,1300:2.5: water, sea water and brine "
                   "in the seed's model, and three heavier liquids)")  # fmt: skip
    v.add_argument("--config", metavar="F", help="controller TOML (default: configs/controller/walk.toml)")
    v.add_argument("--params", metavar="F", help="parameter file (best/<run>.json): its parameters, controller "
                   "(unless --config), warm-up and swing mode; not its cell, liquid or duration")  # fmt: skip
    v.add_argument("--duration", type=float, metavar="S", help="simulated seconds per walk (default 60)")
    v.add_argument("--window", type=float, metavar="S", help="measure the speed over the last S seconds (default 20)")
    v.add_argument("--switch-at", type=float, metavar="S", help="start every cell in water at its level and "
                   "switch to its liquid at S seconds (default: from standing in its liquid)")  # fmt: skip
    v.add_argument("--plot", metavar="PNG", help="write heat maps (one panel per liquid) to this PNG")
    v.add_argument("--json", action="store_true", help="print the settings, target and cells as one JSON object")
    v.set_defaults(func=_cmd_envelope)

    o = sub.add_parser("optimize", help="run a CMA-ES sweep", description=(
        "Run a sweep of CMA-ES runs (levels x speeds x weights x seeds), all populations of a generation "
        "evaluated together; checkpoints after every generation, --resume continues after a crash."))  # fmt: skip
    o.add_argument("--sweep", required=True, metavar="F", help="sweep TOML (e.g. configs/sweeps/quick.toml)")
    o.add_argument("--out", required=True, metavar="DIR", help="output directory")
    _sweep_run_options(o, "sweep")
    o.add_argument("--seed", type=int, metavar="S", help="sweep seed (default: the file's)")
    o.add_argument("--json", action="store_true", help="print the summary as JSON")
    o.set_defaults(func=_cmd_optimize)

    e = sub.add_parser("export", help="replay best walks of a sweep and write them as USD", description=(
        "Replay the best walk of every run of a sweep directory (all runs in one batch), or the walk of one "
        "best file (best/<run>.json), exactly as the sweep walked it, and write it as a USD animation with the "
        "run, speed, liquid, fitness, parameters and metrics in the layer metadata. Output paths are checked "
        "before the walks are simulated."))  # fmt: skip
    e.add_argument("source", metavar="DIR|PARAMS", help="sweep output directory (warpwalk optimize --out) or best file")
    e.add_argument("--usd", required=True, metavar="PATH", help="for a sweep: directory of <run>.<format> files "
                   "(created if absent); for a best file: the USD file (.usda, .usdc, .usdz)")  # fmt: skip
    e.add_argument("--format", choices=["usda", "usdc", "usdz"], help="file format of a sweep's files (default usda)")
    e.add_argument("--fps", type=float, default=60.0, help="frames per second (default 60)")
    _usd_shapes_option(e)
    e.add_argument("--json", action="store_true", help="print a JSON list: per file the walk summary (as walk --json) "
                   "plus run, params_file, fitness and usd")  # fmt: skip
    e.set_defaults(func=_cmd_export)

    pl = sub.add_parser("plot", help="PNG plots of a sweep or of a best walk", description=(
        "Plot a sweep directory (best fitness so far per run without its penalties, each generation's candidates "
        "by outcome, the best parameters per run, each non-zero metric of the generation's best) or a best file's "
        "walk, replayed as the sweep walked it at 30 fps (COM speed vs desired, learned velocity curve, Delta, joint "
        "targets vs actual, liquid forces, filmstrip)."))  # fmt: skip
    pl.add_argument("source", metavar="DIR|PARAMS", help="sweep output directory or best file (best/<run>.json)")
    pl.add_argument("--out", metavar="PNG", help="output PNG (default: DIR/plots.png, or beside the best file "
                    "with the suffix .png)")  # fmt: skip
    pl.set_defaults(func=_cmd_plot)

    c = sub.add_parser("combine", help="assemble the combined controller from sweep runs", description=(
        "Write a controller file for the state combiner (SPEC 6.11): the base controller plus one [[variant]] "
        "table per (speed, level) with the optimized curves' knots of that run's best file. The runs with the "
        "chosen weights must cover a full grid of speeds x levels, once each, or, where a cell was run in several "
        "sweeps, once with a best walk that passed the speed and balance tests (their walks may differ in "
        "duration and warm-up; controller and swing mode must be the same). Each set is its run's own unless "
        "--seed-rules is given. Walk with it: warpwalk walk --config CONTROLLER.toml."))  # fmt: skip
    c.add_argument("dirs", nargs="+", metavar="DIR", help="sweep output directories")
    c.add_argument("--out", required=True, metavar="CONTROLLER.toml", help="output controller file")
    c.add_argument("--weights", type=_weights, default=(3.0, 6.0, 1.0), metavar="A,B,C",
                   help="objective weights of the runs to combine (default 3,6,1)")  # fmt: skip
    c.add_argument("--base", metavar="F", help="base controller TOML (default: configs/controller/walk.toml)")
    c.add_argument("--seed-rules", action="store_true", help="apply the seed's two rules (SPEC 6.11): the swing "
                   "ankle of the levels >= 0.25 m their mean per speed, the last pelvis-torso key 0.4623 h - 0.0156 "
                   "rad (docs/paper_study.md measures the combined controller with and without them)")  # fmt: skip
    c.set_defaults(func=_cmd_combine)

    k = sub.add_parser("calibrate", help="normalization constants of the objective (seed's procedure)", description=(
        "Run the sweep's grid with single-criterion weights (1,0,0), (0,1,0), (0,0,1) (at level 0, where the "
        "drag is 0, only the first two) into DIR (the derived "
        "sweep is DIR/calibration.toml; checkpoints as optimize) and write DIR/norms.toml: each constant is the "
        "mean over the runs that optimize its term alone of that term per second at the run's best candidate. "
        "Paste its norm_energy, norm_accel and norm_drag lines into a sweep's [problem] table; without them "
        "the objective uses its cheap default (see warpwalk/objective.py)."))  # fmt: skip
    k.add_argument("--sweep", required=True, metavar="F", help="sweep TOML whose grid to calibrate on")
    k.add_argument("--out", required=True, metavar="DIR", help="output directory")
    k.add_argument("--generations", type=int, metavar="G", help="CMA-ES generations per run (default: the sweep's)")
    _sweep_run_options(k, "calibration")
    k.add_argument("--json", action="store_true", help="print norms, runs per norm, penalized runs and paths as JSON")
    k.set_defaults(func=_cmd_calibrate)

    b = sub.add_parser("bench", help="measure simulation throughput", description=(
        "Measure candidate-steps per second and real-time factor for batches of N candidates: passive "
        "simulation with ground contact, the same in 0.5 m of water, and the default walk in 0.5 m of water; "
        "and MuJoCo rollout on the exported MJCF (2 and 1 threads, without and with its fluid model) side by "
        "side when mujoco is installed. Warm-up/compile and set-up time are reported separately."))  # fmt: skip
    b.add_argument("--candidates", type=int, nargs="+", metavar="N", default=[1, 16, 64, 256, 1024, 4096],
                   help="batch sizes (default: 1 16 64 256 1024 4096)")  # fmt: skip
    b.add_argument("--duration", type=float, default=0.1, metavar="S",
                   help="simulated seconds per measurement (default: 0.1; small batches run longer)")  # fmt: skip
    b.add_argument("--threads", type=int, metavar="T", help="warpwalk launch threads (default: the CPU count)")
    b.add_argument("--repeat", type=int, default=1, metavar="K",
                   help="report the best of K rounds, each timing every measurement once in turn (default: 1)")  # fmt: skip
    b.add_argument("--drag-model", default="seed", metavar="seed|reynolds",
                   help="the water's drag model in the liquid and walk scenarios (default: seed)")  # fmt: skip
    b.add_argument("--profile", type=int, nargs="?", const=PROFILE_CANDIDATES, metavar="N",
                   help="also the cost of each part of a walk step (kinematics, contacts, liquid, controller, ABA, "
                   f"integration, metrics) [us per candidate-step] for N walks of the walk scenario (default "
                   f"{PROFILE_CANDIDATES}) after a short walk (see warpwalk/profile.py)")  # fmt: skip
    b.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo comparison")
    b.add_argument("--json", action="store_true", help="print the raw figures as JSON")
    b.set_defaults(func=_cmd_bench)
    return p


def _error_line(e: BaseException) -> str:
    """The one line that the user sees for an error in their input or their system."""
    if isinstance(e, OSError):  # a file that cannot be written or read (disk full, permissions, ...)
        return f"{e.filename + ': ' if e.filename else ''}{e.strerror or e}"
    if isinstance(e, RecursionError):
        return "input nested too deeply (a config, parameter or JSON file with thousands of nested arrays or tables?)"
    if isinstance(e, MemoryError):
        return "out of memory (a size in the input too large for this machine?)"
    return str(e).splitlines()[0] if str(e) else "invalid input"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        args = build_parser().parse_args(argv)
        with options_named():
            return args.func(args)
    except (UserError, OSError, RecursionError, MemoryError) as e:
        if "--debug" in argv:
            raise
        print(f"warpwalk: error: {_error_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("warpwalk: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

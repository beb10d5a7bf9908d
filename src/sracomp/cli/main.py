"""``sracomp`` command line: simulate, compare, info (and the commands of the adapters).

Errors a user can cause are printed as one line on stderr with exit code 2; nothing is written
until the work it belongs to has succeeded.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from sracomp.cli.calibrate import add_calibrate_parser
from sracomp.cli.common import (
    OneLineParser,
    add_engine_options,
    add_jobs_option,
    add_robot_options,
    build_setup,
    check_jobs,
    csv_list,
    engines,
    join_negative_values,
    load_config,
    method_help,
    physics_options,
    pick_conditions,
)
from sracomp.cli.common import seed as seed_type
from sracomp.cli.runs import run_and_write, stderr_console
from sracomp.errors import SracompError

if TYPE_CHECKING:
    from rich.console import Console

    from sracomp.evaluation.compare import CompareRow


def cmd_simulate(args: argparse.Namespace) -> int:
    """One run of a method on a preset; writes metrics.json, trajectory.csv, figure.png."""
    from sracomp.evaluation.compare import validate_grid
    from sracomp.io.torso_csv import read_torso_csv
    from sracomp.motion.presets import PRESETS, make_trajectory

    controller, known = load_config(args)
    validate_grid([args.preset], [args.method])
    cond = pick_conditions(args.conditions, known)
    if args.trajectory:
        traj, main_axis = read_torso_csv(args.trajectory), None
    else:
        traj, main_axis = make_trajectory(args.preset), PRESETS[args.preset].main_axis
    setup = build_setup(args, controller)
    run_and_write(args, setup, traj, cond, main_axis)
    return 0


def print_compare_table(rows: Sequence[CompareRow], console: Console) -> None:
    """The comparison as one rich table per condition set (lengths in mm)."""
    from rich.table import Table

    def mm(v: float) -> str:
        return "–" if v != v else f"{1000 * v:.1f}"

    cols = (
        "engine",
        "preset",
        "method",
        "axis",
        "e",
        "s",
        "D_E",
        "RMS",
        "max",
        "rot °",
        "atten",
        "viol",
    )
    for cond in dict.fromkeys(r.conditions for r in rows):
        table = Table(title=f"{cond} conditions (lengths in mm)")
        for col in cols:
            left = col in ("engine", "preset", "method")
            table.add_column(col, justify="left" if left else "right")
        for r in rows:
            if r.conditions == cond:
                table.add_row(
                    r.engine,
                    r.preset,
                    r.method,
                    r.axis,
                    mm(r.e),
                    mm(r.s),
                    f"{r.d_e:.3f}",
                    f"{1000 * r.rms_pos:.2f}",
                    mm(r.max_pos),
                    f"{r.rms_rot_deg:.1f}",
                    f"{r.attenuation:.1f}×",
                    str(r.violations),
                )
        console.print(table)


def cmd_compare(args: argparse.Namespace) -> int:
    """Every preset × method × condition set; writes compare.md, compare.json, compare.png."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from sracomp.compensation.methods import METHOD_SPECS
    from sracomp.evaluation.compare import run_compare_seeds, validate_grid
    from sracomp.evaluation.runs import seeds_markdown, write_compare
    from sracomp.io.atomic import prepare_dir
    from sracomp.motion.presets import PRESETS

    controller, known = load_config(args)
    presets = list(PRESETS) if args.presets == "all" else csv_list(args.presets)
    methods = list(METHOD_SPECS) if args.methods == "all" else csv_list(args.methods)
    validate_grid(presets, methods)
    conds = [pick_conditions(c, known) for c in csv_list(args.conditions)]
    if not (presets and methods and conds):
        raise SracompError("need at least one preset, method and condition set")
    if args.seeds < 1:
        raise SracompError(f"--seeds must be at least 1, got {args.seeds}")
    check_jobs(args.jobs)
    seeds = list(range(args.seed, args.seed + args.seeds))
    setup = build_setup(args, controller)
    prepare_dir(args.out)
    console = stderr_console()
    engine_names = engines(args)
    total = len(presets) * len(methods) * len(conds) * len(engine_names) * len(seeds)
    start = time.perf_counter()
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task("comparing", total=total)

        def on_run(seed: int, cond: str, preset: str, method: str) -> None:
            bar.update(task, advance=1, description=f"seed {seed} {cond}/{preset}/{method}")

        by_seed = run_compare_seeds(
            setup,
            presets,
            methods,
            conds,
            seeds,
            on_run=on_run,
            engines=engine_names,
            physics=physics_options(args),
            workers=args.jobs,
        )
    rows = by_seed[seeds[0]]
    meta = {
        "arm": setup.arm.name,
        "mount": setup.mount.side,
        "q0": [float(x) for x in setup.q0],
        "presets": presets,
        "methods": methods,
        "conditions": [c.name for c in conds],
        "engines": engine_names,
        "seed": args.seed,
        "seeds": seeds,
        "jobs": args.jobs,
        "wall_time_s": time.perf_counter() - start,
    }
    files = write_compare(
        args.out, rows, meta, figure=not args.no_figure, by_seed=by_seed if len(seeds) > 1 else None
    )
    print_compare_table(rows, console)
    if len(seeds) > 1:
        console.print(
            f"RMS EE position error (mm) over seeds {seeds[0]}–{seeds[-1]}, mean ± 95 % interval:",
            highlight=False,
        )
        console.print(seeds_markdown(by_seed), highlight=False, markup=False)
    console.print(
        f"{total} runs in {meta['wall_time_s']:.1f} s; wrote " + ", ".join(str(f) for f in files)
    )
    return 0


def cmd_ros(args: argparse.Namespace) -> int:
    """Run one of the ROS 1 nodes (sracomp.ros1.node, sim_driver, tf_player)."""
    from importlib import import_module

    module = {"node": "node", "driver": "sim_driver", "play": "tf_player"}[args.node]
    return int(import_module(f"sracomp.ros1.{module}").main(args.rest))


def cmd_ros2(args: argparse.Namespace) -> int:
    """Run one of the ROS 2 programs (sracomp.ros2: node, sim_driver, player, record, sim)."""
    from importlib import import_module

    module = {"node": "node", "driver": "sim_driver", "play": "player", "record": "record",
              "sim": "sim"}[args.node]  # fmt: skip
    return int(import_module(f"sracomp.ros2.{module}").main(args.rest))


def cmd_bench(args: argparse.Namespace) -> int:
    """The control-step latency benchmark (benchmarks/timing/step_latency.py) on this machine."""
    import json

    from sracomp.evaluation.latency import DEFAULT_METHODS, format_table, method_config, run
    from sracomp.kinematics.arm import BUILTIN_ARMS

    arms = csv_list(args.arms)
    methods = csv_list(args.methods) if args.methods else list(DEFAULT_METHODS)
    for a in arms:
        if a not in BUILTIN_ARMS:
            raise SracompError(f"unknown arm {a!r}; built-in arms: {', '.join(BUILTIN_ARMS)}")
    for m in methods:
        method_config(m)  # unknown names and the oracle: a one-line error
    if args.steps < 1000:
        raise SracompError("--steps must be at least 1000")
    console = stderr_console()
    console.print(
        f"timing {', '.join(methods)} on {', '.join(arms)}: {args.steps} steps each "
        "(a minute or two)"
    )
    report = run(arms, methods, args.steps, on_progress=lambda m: console.print(m))
    print(json.dumps(report, indent=2) if args.json else format_table(report))
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """List arms, presets, methods, condition sets and every option, one table per kind."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from sracomp.app.loop import LiveConfig
    from sracomp.compensation.controller import ControllerConfig
    from sracomp.compensation.methods import METHOD_SPECS
    from sracomp.config import describe, format_value
    from sracomp.kinematics.arm import BUILTIN_ARMS
    from sracomp.motion.presets import PRESETS
    from sracomp.sim.conditions import CONDITIONS, Conditions

    # Wide enough that no key a user must type is ever cut: keys never wrap, text folds.
    console = Console(width=max(120, Console().width), soft_wrap=False)

    def table(title: str, columns: Sequence[str]) -> Table:
        t = Table(title=escape(title), title_justify="left", expand=False)
        for k, col in enumerate(columns):
            if k == 0:
                t.add_column(col, no_wrap=True, style="bold")
            else:
                t.add_column(col, overflow="fold")
        return t

    t = table("arms (--robot)", ("name", "what"))
    for name in BUILTIN_ARMS:
        t.add_row(name, "built-in")
    t.add_row("PATH.urdf", "any serial arm's URDF (--base-frame, --ee-frame)")
    console.print(t)
    t = table("presets (--preset)", ("name", "motion"))
    for p in PRESETS.values():
        t.add_row(p.name, p.description)
    console.print(t)
    t = table("methods (--method)", ("name", "what"))
    for m in METHOD_SPECS.values():
        t.add_row(m.name, m.description)
    console.print(t)
    t = table(
        "condition sets (--conditions)",
        ("name", "speed limit (rad/s)", "rate (Hz)", "latency (s)", "noise (m)", "noise (°)"),
    )
    for c in CONDITIONS.values():
        t.add_row(
            c.name,
            format_value(c.velocity_limit) if c.velocity_limit else "arm's own",
            format_value(c.rate),
            format_value(c.latency),
            format_value(c.noise_pos),
            format_value(c.noise_rot_deg),
        )
    console.print(t)
    for title, cls in (
        ("controller options: the [controller] table of --config", ControllerConfig),
        ("condition set options: the [conditions] table of --config", Conditions),
        ("live loop options (sracomp run, the ROS node)", LiveConfig),
    ):
        t = table(title, ("key", "default", "unit", "meaning"))
        for row in describe(cls):
            t.add_row(*row)
        console.print(t)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = OneLineParser(
        prog="sracomp",
        description="Human motion compensation for a supernumerary robotic arm.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    _add_simulate(sub)
    _add_compare(sub)
    from sracomp.cli import record, replay, run, xsens_sim
    from sracomp.cli.evaluate import add_command as add_evaluate
    from sracomp.cli.posture import add_command as add_posture
    from sracomp.cli.warm import add_command as add_warm

    for command in (replay, run, record, xsens_sim):  # the help lists them in this order
        command.add_command(sub)
    add_warm(sub)
    add_evaluate(sub)
    add_posture(sub)

    _add_ros(sub)
    _add_bench(sub)
    add_calibrate_parser(sub)

    p = sub.add_parser("info", help="list arms, presets, methods, condition sets and options")
    p.set_defaults(func=cmd_info)
    return parser




def _add_simulate(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("simulate", help="simulate one method on one torso motion preset")
    p.add_argument("--preset", default="ud", help="torso motion preset")
    p.add_argument(
        "--trajectory",
        metavar="FILE.csv",
        help="torso trajectory CSV (t, px, py, pz, qw, qx, qy, qz) instead of a preset",
    )
    p.add_argument("--method", default="rjm", help=method_help())
    p.add_argument("--conditions", default="paper", help="paper, datasheet, ideal")
    p.add_argument("--out", default="runs/simulate", help="output folder")
    p.add_argument("--seed", type=seed_type, default=0, help="sensor noise seed")
    p.add_argument("--no-figure", action="store_true", help="skip figure.png")
    add_robot_options(p)
    add_engine_options(p)
    p.set_defaults(func=cmd_simulate)


def _add_compare(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("compare", help="compare methods on presets under condition sets")
    p.add_argument("--presets", default="ud,lr,fb,random3d", help="comma-separated presets, or all")
    p.add_argument(
        "--methods", default="none,nbm,rjm,oracle", help="comma-separated methods, or all"
    )
    p.add_argument("--conditions", default="paper", help="comma-separated condition sets")
    p.add_argument("--out", default="runs/compare", help="output folder")
    p.add_argument(
        "--seed", type=seed_type, default=0, help="sensor noise seed (the first of --seeds)"
    )
    p.add_argument(
        "--seeds",
        type=int,
        default=1,
        metavar="N",
        help="run N seeds from --seed; with N > 1 also writes compare_seeds.md, each cell's "
        "RMS as mean ± its 95 %% interval",
    )
    p.add_argument("--no-figure", action="store_true", help="skip compare.png")
    add_jobs_option(p)
    add_robot_options(p)
    add_engine_options(p, several=True)
    p.set_defaults(func=cmd_compare)


def _add_ros(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``sracomp ros`` and ``sracomp ros2``: a ROS program by name (not imported here)."""
    p = sub.add_parser(
        "ros",
        help="ROS 1 nodes: the compensation node, a simulated driver, a TF player (needs rospy)",
        description="Run a ROS 1 program; `sracomp ros PROGRAM --help` lists its options "
        "(each also a private ROS parameter of the same name).",
    )
    p.add_argument(
        "node",
        choices=("node", "driver", "play"),
        help="node: compensation; driver: simulated arm; play: TF player",
    )
    p.add_argument("rest", nargs=argparse.REMAINDER, help="options of that node (see --help)")
    p.set_defaults(func=cmd_ros)

    p = sub.add_parser(
        "ros2",
        help="ROS 2 Jazzy: the compensation node, a simulated driver, a bridge player, a "
        "recorder, the whole loop in one command (needs rclpy: make .venv-ros2)",
        description="Run a ROS 2 program; `sracomp ros2 PROGRAM --help` lists its options "
        "(each also a ROS 2 parameter of the same name).",
    )
    p.add_argument(
        "node",
        choices=("node", "driver", "play", "record", "sim"),
        help="node: compensation (lifecycle); driver: simulated arm; play: bridge player; "
        "record: MCAP bag of a session; sim: driver + node + player",
    )
    p.add_argument("rest", nargs=argparse.REMAINDER, help="options of that program (see --help)")
    p.set_defaults(func=cmd_ros2)


def _add_bench(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("bench", help="time the control step on this machine (see benchmarks/)")
    p.add_argument("--steps", type=int, default=100_000, help="steps per method")
    p.add_argument("--arms", default="gen3lite,panda", help="comma-separated built-in arms")
    p.add_argument(
        "--methods",
        help="comma-separated methods as in compare (default: rjm,nbm,ours,hqp,none)",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=cmd_bench)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sracomp`` console script."""
    try:
        return _main(argv)
    finally:
        try:
            sys.stdout.flush()
        except (BrokenPipeError, ValueError):
            _quiet_stdout()


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    try:
        return int(args.func(args))
    except SracompError as exc:
        message = " ".join(str(exc).split())  # always one line
        sys.stderr.write(f"sracomp: error: {message}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("sracomp: interrupted\n")
        return 130
    except BrokenPipeError:
        _quiet_stdout()
        sys.stderr.write("sracomp: error: output closed by its reader (broken pipe)\n")
        return 2
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename else ""
        sys.stderr.write(f"sracomp: error: {exc.strerror or exc}{where}\n")
        return 2


def _quiet_stdout() -> None:
    """Point stdout at /dev/null: its reader is gone, and Python's final flush would otherwise
    print a second error."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())

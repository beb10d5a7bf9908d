"""``sracomp simulate`` and ``sracomp compare``: one method on one motion, or the grid of methods
× motions × condition sets, through the simulation loop."""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from sracomp.cli.common import (
    add_engine_options,
    add_jobs_option,
    add_robot_options,
    add_single_run_options,
    build_setup,
    check_jobs,
    csv_list,
    engines,
    load_config,
    method_help,
    physics_options,
    pick_conditions,
)
from sracomp.cli.common import seed as seed_type
from sracomp.cli.runs import batch_progress, run_and_write, stderr_console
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
    with batch_progress(console) as bar:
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


def add_simulate(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("simulate", help="simulate one method on one torso motion preset")
    p.add_argument("--preset", default="ud", help="torso motion preset")
    p.add_argument(
        "--trajectory",
        metavar="FILE.csv",
        help="torso trajectory CSV (t, px, py, pz, qw, qx, qy, qz) instead of a preset",
    )
    p.add_argument("--method", default="rjm", help=method_help())
    p.add_argument("--conditions", default="paper", help="paper, datasheet, ideal")
    add_single_run_options(p, "runs/simulate")
    p.set_defaults(func=cmd_simulate)


def add_compare(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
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

"""``sracomp warm``: compile the control step's kernels now (:mod:`sracomp.app.warm`)."""

from __future__ import annotations

import argparse


def add_command(sub: argparse._SubParsersAction) -> None:
    """Add ``sracomp warm``."""
    from sracomp.cli.common import add_jobs_option

    p = sub.add_parser(
        "warm",
        help="compile the control step's kernels now, on every core (make demo and make test "
        "run it; the first run after an install would otherwise do it)",
    )
    p.add_argument(
        "--arms",
        default="gen3lite",
        help="comma-separated built-in arms or URDF paths whose numbers of joints to compile",
    )
    p.add_argument(
        "--force", action="store_true", help="load or compile even when the cache has them"
    )
    add_jobs_option(p)
    p.set_defaults(func=cmd_warm)


def cmd_warm(args: argparse.Namespace) -> int:
    """Compile the kernels for each arm's number of joints."""
    from sracomp.app.warm import warm_arms
    from sracomp.cli.common import check_jobs, csv_list
    from sracomp.kinematics.arm import ArmModel

    check_jobs(args.jobs)
    arms = [ArmModel.load(name) for name in csv_list(args.arms)]
    for n, took in warm_arms(arms, print, min(args.jobs, 2), force=args.force).items():
        if took == 0.0:
            print(f"the control step for {n}-joint arms is compiled already (numba's cache)")
    return 0

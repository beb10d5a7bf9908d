"""``sracomp replay``: the compensation on a recording of any format (MVNX, CSV, C3D, BVH,
ROS bags) through the simulation loop; outputs as ``simulate``'s."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sracomp.cli.common import (
    add_single_run_options,
    build_setup,
    load_config,
    method_help,
    pick_conditions,
)
from sracomp.errors import SracompError


def cmd_replay(args: argparse.Namespace) -> int:
    """Compensation on a recording through the kinematic simulator (outputs as simulate)."""
    from sracomp.cli.runs import run_and_write
    from sracomp.evaluation.compare import validate_grid
    from sracomp.io.recordings import load_recording, recorded_conditions
    from sracomp.motion.stillness import HOME_WINDOW, homing_plan

    controller, known = load_config(args)
    validate_grid([], [args.method])
    if args.write_bag and Path(args.write_bag).exists():
        raise SracompError(
            f"{args.write_bag} exists; choose a new name (bags are never overwritten)"
        )
    traj, report = load_recording(args.file, args.segment, args)
    if args.home_at is not None:
        if not args.home_at >= 0.0:
            raise SracompError(f"--home-at must be ≥ 0 s, got {args.home_at:g}")
        traj = traj.from_time(float(traj.t[0]) + args.home_at)
        report = f"{report}\nreplaying from t = {args.home_at:g} s (--home-at)"
    plan = homing_plan(traj, HOME_WINDOW)
    note = plan.note(HOME_WINDOW)
    if note:
        report = f"{report}\n{note}"
    if args.conditions == "recorded":
        cond = recorded_conditions(traj)
    else:
        cond = pick_conditions(args.conditions, known)
    setup = build_setup(args, controller)
    rec = run_and_write(args, setup, traj, cond, None, header=report, home_at=plan.home_at)
    if args.write_bag:
        from sracomp.io.bags import write_run_bag

        out = write_run_bag(
            args.write_bag, rec.result, world_frame=args.world_frame, torso_frame=args.torso_frame
        )
        print(f"wrote the joint states, EE pose and torso TF to {out}", file=sys.stderr)
    return 0


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``replay``."""
    p = sub.add_parser("replay", help="run the compensation on a recording (MVNX, CSV, bag)")
    p.add_argument(
        "file",
        help="recording: .mvnx, .csv (t,px,py,pz,qw,qx,qy,qz), .c3d (markers), .bvh, a ROS 1 "
        ".bag or a ROS 2 bag folder (sqlite3 or MCAP)",
    )
    p.add_argument("--method", default="rjm", help=method_help())
    p.add_argument(
        "--conditions",
        default="recorded",
        help="recorded (the file's rate, no added delay or noise), paper, datasheet, ideal",
    )
    p.add_argument("--segment", default="T8", help="MVNX segment used as the torso")
    _add_format_options(p)
    p.add_argument(
        "--home-at",
        type=float,
        metavar="T",
        help="start the replay (and its 0.5 s homing) T s into the recording; without it, "
        "replay homes at the start and warns if the torso moved more than 10 mm there",
    )
    add_single_run_options(p, "runs/replay")
    p.set_defaults(func=cmd_replay)


def _add_format_options(p: argparse.ArgumentParser) -> None:
    """What the optical formats (C3D, BVH) and the bags need to find the torso."""
    g = p.add_argument_group("optical motion capture (C3D markers, BVH)")
    g.add_argument(
        "--markers",
        metavar="A,B,C",
        help="C3D: three or more torso markers the torso pose is fitted to (default: the trunk "
        "markers of the Plug-in Gait, ISB, Qualisys or OptiTrack set the file names)",
    )
    g.add_argument(
        "--heading",
        type=float,
        metavar="DEG",
        help="C3D: the subject's forward direction in the lab (deg about the up axis; default: "
        "from the markers' left/right or front/back names)",
    )
    g.add_argument(
        "--joint",
        help="BVH: the joint used as the torso (default: the first of T8, Chest4, Spine2, …, "
        "Spine the file has; the choice is printed)",
    )
    g.add_argument(
        "--units",
        choices=("m", "cm", "mm", "in"),
        help="C3D/BVH length unit (default: the C3D file's POINT:UNITS; for BVH, the unit that "
        "makes the skeleton 1-2.5 m tall)",
    )
    g.add_argument(
        "--up",
        choices=("y", "z"),
        help="C3D/BVH up axis (default: C3D's POINT:Y_SCREEN, else z; BVH y)",
    )
    g = p.add_argument_group("bags (the Xsens bridge's TF or link states)")
    g.add_argument(
        "--bag-source",
        choices=("auto", "tf", "link_states"),
        default="auto",
        help="where the torso pose comes from (default: TF if present)",
    )
    g.add_argument("--world-frame", default="world", help="TF parent frame")
    g.add_argument(
        "--torso-frame",
        default="skeleton_t8",
        help="TF child frame / link state name of the torso",
    )
    g.add_argument(
        "--link-states-topic",
        default="/xsens/link_states",
        help="LinkStateArray topic",
    )
    g.add_argument(
        "--write-bag",
        metavar="OUT.bag",
        help="also write the commanded joint states, EE pose and torso TF as a bag "
        "(ROS 1 for .bag, else a ROS 2 MCAP bag folder)",
    )

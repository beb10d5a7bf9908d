"""``sracomp calibrate``: estimate the mount from a session and write it as a ``[mount]`` table."""

from __future__ import annotations

import argparse
import math
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sracomp.cli.common import add_robot_options, mount_from_args
from sracomp.errors import SracompError

if TYPE_CHECKING:
    from sracomp.kinematics.mount_fit import MountFit

WINDOW_HELP = "zero-phase smoothing of the torso samples before the fit (s; 0: none)"


def add_calibrate_parser(sub: argparse._SubParsersAction) -> None:
    """The ``calibrate`` subcommand."""
    p = sub.add_parser(
        "calibrate",
        help="estimate the torso → arm-base mount from a session (fixed point or tracker)",
    )
    p.add_argument("session", help="session CSV: t, px..qz, q_<joint>..., [ee_x, ee_y, ee_z]")
    p.add_argument("--out", default="mount.toml", help="the [mount] config file to write")
    p.add_argument(
        "--tracker",
        metavar="FILE.csv",
        help="optical tracker log of the EE (t, x, y, z; the session's clock): the tracker "
        "procedure, interpolated at the session's samples",
    )
    p.add_argument("--smooth", type=float, default=0.5, help=WINDOW_HELP)
    add_robot_options(p)
    p.set_defaults(func=cmd_calibrate)


def mount_toml(fit: MountFit, nominal_label: str) -> str:
    """The ``[mount]`` table of a :class:`~sracomp.kinematics.mount_fit.MountFit`."""
    from sracomp.spatial import matrix_to_quat

    m = fit.mount
    q = matrix_to_quat(m.r_hb)
    std = fit.std

    def vec(v: np.ndarray, fmt: str = ".6f") -> str:
        return "[" + ", ".join(format(float(x), fmt) for x in v) + "]"

    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    return (
        f"# sracomp calibrate, {stamp}: {fit.procedure} procedure, "
        f"{fit.samples} samples, started from the {nominal_label} mount\n"
        "[mount]\n"
        f"p_hb = {vec(m.p_hb)}  # m, Σ_B's origin in Σ_H (T8)\n"
        f"q_hb = {vec(q, '.8f')}  # R_B^H, w, x, y, z\n"
        f'side = "{m.side}"\n'
        f"std_mm = {vec(1000 * std[:3], '.3f')}\n"
        f"std_deg = {vec(np.degrees(std[3:]), '.4f')}\n"
        f'procedure = "{fit.procedure}"\n'
        f"samples = {fit.samples}\n"
    )


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Read the session, fit, print the estimate and its uncertainty, write ``--out``."""
    import sys

    from sracomp.evaluation.runs import write_text
    from sracomp.io.session_csv import merge_tracker, read_session_csv, read_tracker_csv
    from sracomp.kinematics.arm import ArmModel
    from sracomp.kinematics.mount_fit import calibrate_mount

    out = Path(args.out)
    if out.suffix.lower() != ".toml":
        raise SracompError("calibrate writes a TOML config: give --out FILE.toml")
    if not out.parent.is_dir():
        raise SracompError(f"--out: folder {out.parent} does not exist")
    if not (math.isfinite(args.smooth) and args.smooth >= 0.0):
        raise SracompError(f"--smooth must be >= 0 s, got {args.smooth:g}")
    arm = ArmModel.load(args.robot, args.base_frame, args.ee_frame)
    nominal = mount_from_args(args)
    data = read_session_csv(args.session, arm.joint_names)
    if args.tracker:
        data = merge_tracker(data, *read_tracker_csv(args.tracker))
    if not arm.limits.within(data.q.min(axis=0)) or not arm.limits.within(data.q.max(axis=0)):
        raise SracompError(f"{args.session}: joint positions outside the arm's limits")
    ee_b = np.array([arm.fk(q)[0] for q in data.q])
    fit = calibrate_mount(data.t, data.p_h, data.q_h, ee_b, nominal, data.tracked, args.smooth)
    say = sys.stderr.write
    dp = 1000 * (fit.mount.p_hb - nominal.p_hb)
    say(
        f"{fit.procedure} calibration from {fit.samples} samples "
        f"({data.t[-1] - data.t[0]:.1f} s): residual RMS {1000 * fit.residual_rms:.2f} mm\n"
        f"  p_hb = {np.round(fit.mount.p_hb, 4).tolist()} m "
        f"(± {np.round(1000 * fit.std[:3], 2).tolist()} mm; "
        f"{np.round(dp, 1).tolist()} mm from the {nominal.side} mount)\n"
        f"  rotation ± {np.round(np.degrees(fit.std[3:]), 3).tolist()}° about Σ_H x, y, z\n"
    )
    if fit.poorly_observed:
        say(
            "warning: the motion did not separate "
            f"{', '.join(fit.poorly_observed)} (uncertainty above 1 mm / 0.2°): record a "
            "longer session with more torso rotation (lean, twist, nod), see "
            "docs/calibration.md\n"
        )
    write_text(out, mount_toml(fit, nominal.side))
    say(f"wrote {out}: pass it with --config to simulate, replay, run or the ROS node\n")
    return 0

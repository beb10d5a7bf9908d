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
    p.add_argument(
        "--force",
        action="store_true",
        help="write a fit that leaves a parameter unknown or is implausible (refused otherwise)",
    )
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




def session_jump(t: np.ndarray, p: np.ndarray, q: np.ndarray) -> str | None:
    """The first step between consecutive torso samples of a session that the controller's
    plausibility gate would refuse with its default envelope (a re-anchoring, a glitch), said
    in words; None if none."""
    from sracomp.compensation.controller import ControllerConfig
    from sracomp.compensation.step import GATE_SLACK_P, GATE_SLACK_Q

    speed, rate = ControllerConfig().max_torso_speed, ControllerConfig().max_torso_rate
    dt = np.diff(t)
    dist = np.linalg.norm(np.diff(p, axis=0), axis=1)
    dots = np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=1)), 0.0, 1.0)
    angle = 2.0 * np.arccos(dots)
    bad = (dist > GATE_SLACK_P + speed * dt) | (angle > GATE_SLACK_Q + rate * dt)
    if not np.any(bad):
        return None
    k = int(np.argmax(bad))
    return (
        f"the torso jumps {1000 * dist[k]:.0f} mm / {math.degrees(angle[k]):.1f}° in "
        f"{1000 * dt[k]:.0f} ms at t = {t[k + 1]:.2f} s (beyond {speed:g} m/s, {rate:g} rad/s: "
        "the controller's plausibility envelope)"
    )


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Read the session, fit, print the estimate and its uncertainty, write ``--out``."""
    import sys

    from sracomp.io.atomic import write_text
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
    jump = session_jump(data.t, data.p_h, data.q_h)
    if jump is not None and not args.force:
        raise SracompError(f"{args.session}: {jump}; such a session cannot be fitted (record "
                           "again, or --force)")  # fmt: skip
    ee_b = np.array([arm.fk(q)[0] for q in data.q])
    fit = calibrate_mount(data.t, data.p_h, data.q_h, ee_b, nominal, data.tracked, args.smooth)
    why = fit.implausible(nominal)
    if fit.unobservable:
        why = (
            f"the session leaves {', '.join(fit.unobservable)} unknown (uncertainty above 10 mm "
            "/ 2°): record more torso rotation (lean, twist, nod; docs/calibration.md)"
        )
    if why is not None and not args.force:
        raise SracompError(f"not writing {out}: {why} (--force writes it anyway)")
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

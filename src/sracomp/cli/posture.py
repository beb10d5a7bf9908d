"""``sracomp posture``: the working posture for an arm and mount, how well it suits
compensation, and a picture of the arm on the torso."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from sracomp.cli.common import add_robot_options, build_setup, load_config
from sracomp.errors import SracompError
from sracomp.kinematics.posture import MAX_SOLVES, suggest_target


def posture_figure(setup: object, path: Path) -> None:
    """Side and top views of the arm at q0 on the torso (Σ_H: x forward, y left, z up)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    arm, mount, q0 = setup.arm, setup.mount, setup.q0  # type: ignore[attr-defined]
    origins_b = arm.joint_origins(q0)
    ee_b, _ = arm.fk(q0)
    chain_b = np.vstack((np.zeros(3), origins_b, ee_b))
    chain_h = mount.p_hb + chain_b @ mount.r_hb.T
    target = setup.posture.target_h if setup.posture is not None else ee_b  # type: ignore[attr-defined]
    # a stand-in torso: chest 0.22 m deep, 0.36 m wide, from 0.35 m below T8 to the shoulders
    box_x, box_y, box_z = (-0.17, 0.05), (-0.18, 0.18), (-0.35, 0.22)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, (i, j, names) in zip(
        axes,
        ((0, 2, ("x forward (m)", "z up (m)")), (0, 1, ("x forward (m)", "y left (m)"))),
        strict=True,
    ):
        lo = (box_x, box_y, box_z)
        ax.add_patch(
            plt.Rectangle((lo[i][0], lo[j][0]), lo[i][1] - lo[i][0], lo[j][1] - lo[j][0],
                          color="0.85", zorder=0, label="torso")
        )  # fmt: skip
        ax.plot(chain_h[:, i], chain_h[:, j], "-o", color="tab:blue", lw=3, ms=5, label="arm")
        ax.plot(chain_h[-1, i], chain_h[-1, j], "s", color="tab:red", ms=9, label="EE")
        ax.plot(target[i], target[j], "x", color="k", ms=10, mew=2, label="target")
        ax.plot(0, 0, "+", color="k", ms=10, label="T8 (Σ_H)")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    axes[0].set_title("side view")
    axes[1].set_title("top view")
    axes[1].legend(loc="best", fontsize=8)
    rep = setup.posture  # type: ignore[attr-defined]
    if rep is not None:
        fig.suptitle(
            f"{arm.name} on the {mount.side} shoulder: σ_min(J_Mv) {rep.sigma_position:.3f} m/rad "
            f"(worst over ±{100 * rep.excursion:.0f} cm: {rep.worst_sigma_position:.3f}), "
            f"joint margin {rep.limit_margin:.2f} rad"
        )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_posture(args: argparse.Namespace) -> int:
    """Print the working posture, its conditioning and margins; draw it."""
    from rich.console import Console
    from rich.table import Table

    console = Console(stderr=True, soft_wrap=True)
    controller, _ = load_config(args)
    start = time.perf_counter()
    setup = build_setup(
        args, controller, say=lambda text: console.print(text, highlight=False), warm=False
    )
    elapsed = time.perf_counter() - start
    rep = setup.posture
    assert rep is not None
    out = Console(soft_wrap=True)
    t = Table(title=f"working posture: {setup.arm.name}, {setup.mount.side} shoulder")
    t.add_column("joint", no_wrap=True)
    t.add_column("q0 (rad)", justify="right")
    t.add_column("lower", justify="right")
    t.add_column("upper", justify="right")
    t.add_column("margin (rad)", justify="right")
    lim = setup.arm.limits
    for k, name in enumerate(setup.arm.joint_names):
        margin = min(setup.q0[k] - lim.lower[k], lim.upper[k] - setup.q0[k])
        t.add_row(name, f"{setup.q0[k]:.4f}", f"{lim.lower[k]:.3f}", f"{lim.upper[k]:.3f}",
                  f"{margin:.3f}")  # fmt: skip
    out.print(t)
    out.print(
        f"target (torso frame, m): {np.round(rep.target_h, 3).tolist()}\n"
        f"σ_min(J_Mv) {rep.sigma_position:.4f} m/rad, σ_min(J_MR) {rep.sigma_rjm:.4f}; worst over "
        f"the torso moving ±{100 * rep.excursion:.0f} cm: {rep.worst_sigma_position:.4f} and "
        f"{rep.worst_sigma_rjm:.4f}; smallest joint margin {rep.limit_margin:.3f} rad "
        f"(worst {rep.worst_limit_margin:.3f})\n"
        f"set-up {elapsed:.2f} s; --q0 {','.join(f'{x:.4f}' for x in setup.q0)}",
        highlight=False,
    )
    if rep.poorly_conditioned and not args.target:
        console.print(
            "looking for a better-conditioned target in front of the chest (at most "
            f"{MAX_SOLVES} local solves) …",
            highlight=False,
        )
        best = suggest_target(setup.arm, setup.mount)
        if best is not None and best[1].worst_sigma_position > rep.worst_sigma_position:
            console.print(
                f"suggestion: --target {','.join(f'{x:g}' for x in best[0])} "
                f"(worst σ_min(J_Mv) {best[1].worst_sigma_position:.3f} m/rad)",
                highlight=False,
            )
    if args.out:
        path = Path(args.out)
        if path.suffix.lower() != ".png":
            raise SracompError("--out must name a .png file")
        if not path.parent.exists():
            raise SracompError(f"folder {path.parent} does not exist")
        posture_figure(setup, path)
        console.print(f"wrote {path}", highlight=False)
    return 0


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``posture``."""
    p = sub.add_parser(
        "posture", help="the working posture: q0, its conditioning and margins, a figure"
    )
    p.add_argument("--out", metavar="FIGURE.png", help="draw the arm on the torso at q0")
    add_robot_options(p)
    p.set_defaults(func=cmd_posture)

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


def _draw_capsule(ax: object, a: np.ndarray, b: np.ndarray, r: float, color: str) -> None:
    """A capsule's outline in a view: the segment ``a``–``b`` (2-D, m) thickened by ``r``."""
    import matplotlib.pyplot as plt

    d = b - a
    n = np.array([-d[1], d[0]])
    n = r * n / np.linalg.norm(n) if np.linalg.norm(n) > 1e-12 else np.zeros(2)
    ax.add_patch(plt.Polygon([a + n, b + n, b - n, a - n], color=color, lw=0, zorder=0))  # type: ignore[attr-defined]
    for c in (a, b):
        ax.add_patch(plt.Circle(c, r, color=color, lw=0, zorder=0))  # type: ignore[attr-defined]


def posture_figure(setup: object, path: Path, body: list | None = None) -> None:
    """Side and top views of the arm at q0 on the wearer (Σ_H: x forward, y left, z up): the
    body's capsules (the head's sweep lighter) when given, else a stand-in torso box."""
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
        if body is None:
            ax.add_patch(
                plt.Rectangle((lo[i][0], lo[j][0]), lo[i][1] - lo[i][0], lo[j][1] - lo[j][0],
                              color="0.85", zorder=0, label="torso")
            )  # fmt: skip
        for cap in body or ():
            shade = "0.92" if cap.part == "head" else "0.8"
            _draw_capsule(ax, cap.a[[i, j]], cap.b[[i, j]], cap.radius, shade)
        ax.plot(chain_h[:, i], chain_h[:, j], "-o", color="tab:blue", lw=3, ms=5, label="arm")
        ax.plot(chain_h[-1, i], chain_h[-1, j], "s", color="tab:red", ms=9, label="EE")
        ax.plot(target[i], target[j], "x", color="k", ms=10, mew=2, label="target")
        ax.plot(0, 0, "+", color="k", ms=10, label="T8 (Σ_H)")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.set_aspect("equal")
        if body:  # patches do not move the limits: frame the body, the arm and the target
            pts = np.vstack([chain_h, target[None, :]] + [
                np.vstack((c.a - c.radius, c.a + c.radius, c.b - c.radius, c.b + c.radius))
                for c in body])  # fmt: skip
            ax.set_xlim(pts[:, i].min() - 0.05, pts[:, i].max() + 0.05)
            ax.set_ylim(pts[:, j].min() - 0.05, pts[:, j].max() + 0.05)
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
        args, controller, say=lambda text: console.print(text, highlight=False), warm=False,
        explain=True,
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
    body = _print_clearances(out, setup, args.wearer_height)
    if np.isfinite(rep.worst_clearance):
        out.print(f"the search's clearance (head's sweep, neck, trunk, support): "
                  f"{1000 * rep.clearance:.0f} mm at q0, {1000 * rep.worst_clearance:.0f} mm "
                  f"worst over the torso moving ±{100 * rep.excursion:.0f} cm",
                  highlight=False)  # fmt: skip
    if args.out:
        path = Path(args.out)
        if path.suffix.lower() != ".png":
            raise SracompError("--out must name a .png file")
        if not path.parent.exists():
            raise SracompError(f"folder {path.parent} does not exist")
        posture_figure(setup, path, body)
        console.print(f"wrote {path}", highlight=False)
    return 0


def _print_clearances(out: object, setup: object, height: float) -> list:
    """The clearance of every body part from the arm at q0 (the standard body of a wearer
    ``height`` m tall, the head over its sweep), links the joints move and links the mount
    alone places apart; returns the body's capsules."""
    from rich.table import Table

    from sracomp.body.arm_shape import arm_links
    from sracomp.body.clearance import clearances, link_capsules
    from sracomp.body.model import standard_body

    arm, mount, q0 = setup.arm, setup.mount, setup.q0  # type: ignore[attr-defined]
    body = standard_body(height, arm_side=mount.side, mount_p_hb=mount.p_hb)
    links = arm_links(arm)
    found = clearances(link_capsules(arm, mount, q0, links), links, body)
    t = Table(title=f"clearance from the wearer ({height:g} m; the head over its sweep)")
    for col in ("body part", "links", "clearance (mm)", "closest link", "closest part"):
        t.add_column(col, justify="right" if col == "clearance (mm)" else "left")
    for (part, fixed), c in sorted(found.items(), key=lambda kv: kv[1].distance):
        if part == "support" and fixed:
            continue  # the base sits on its own support
        t.add_row(part, "mount" if fixed else "joints", f"{1000 * c.distance:.0f}", c.link,
                  c.body)  # fmt: skip
    out.print(t)  # type: ignore[attr-defined]
    return body


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``posture``."""
    p = sub.add_parser(
        "posture", help="the working posture: q0, its conditioning and margins, a figure"
    )
    p.add_argument("--out", metavar="FIGURE.png", help="draw the arm on the wearer at q0")
    p.add_argument(
        "--wearer-height", type=float, default=1.75, metavar="M",
        help="the standard body's height, for the clearances and the figure (m)",
    )  # fmt: skip
    add_robot_options(p)
    p.set_defaults(func=cmd_posture)

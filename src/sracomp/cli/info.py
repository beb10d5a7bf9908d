"""``sracomp bench`` (the control step's time on this machine) and ``sracomp info`` (arms,
presets, methods, condition sets, options)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from sracomp.cli.common import (
    csv_list,
)
from sracomp.cli.runs import stderr_console
from sracomp.errors import SracompError

if TYPE_CHECKING:
    from rich.table import Table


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
    from sracomp.kinematics.mount import SHOULDER_PRESETS, Mount
    from sracomp.motion.presets import PRESETS
    from sracomp.sim.conditions import CONDITIONS, Conditions
    from sracomp.spatial import matrix_to_quat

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
    t = table(
        "mount presets (--mount): the arm's base frame Σ_B in the torso frame Σ_H (T8: x forward, "
        "y left, z up), what a bracket must realise",
        ("name", "p_HB (m)", "R_HB (rows)", "q_HB (w, x, y, z)"),
    )
    for side in SHOULDER_PRESETS:
        m = Mount.preset(side)
        rows = "; ".join(" ".join(f"{x:g}" for x in row) for row in np.round(m.r_hb, 6) + 0.0)
        q = tuple(float(x) for x in np.round(matrix_to_quat(m.r_hb), 6))
        t.add_row(side, format_value(tuple(float(x) for x in m.p_hb)), rows, format_value(q))
    console.print(t)
    console.print(stop_table(table))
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


#: Joint speeds (rad/s) the stop-time table is given for (and each arm's top speed).
STOP_SPEEDS = (0.1, 0.33, 0.5, 1.0)


def stop_table(table: Callable[[str, Sequence[str]], Table]) -> Table:
    """How long each built-in arm takes to stop (``sracomp.compensation.limits.zero_after``):
    from the last valid sample to the zero command, at the live defaults (60 Hz, 100 ms
    timeout), braking at the arm's slowest joint's acceleration limit."""
    from sracomp.app.loop import LiveConfig
    from sracomp.compensation.limits import zero_after
    from sracomp.kinematics.arm import BUILTIN_ARMS, ArmModel

    live, dt = LiveConfig(), 1.0 / 60.0
    t = table(
        "stop times (live, 60 Hz, --timeout 100 ms): the zero command this long after the last "
        "valid sample, braking at the acceleration limit — max(timeout, timeout/2 + (⌈v/(a·Δt)⌉ "
        "− 1)·Δt), plus up to one period of the loop's scheduling; a refused sample or the "
        "loop's own stop brakes from at once, ⌈v/(a·Δt)⌉ periods",
        ("arm", "a (rad/s²)", *(f"{v:g} rad/s" for v in STOP_SPEEDS), "at its top speed"),
    )
    for name in BUILTIN_ARMS:
        limits = ArmModel.builtin(name).limits
        a, top = float(np.min(limits.acceleration)), float(np.max(limits.velocity))
        times = [zero_after(v, a, dt, live.timeout) for v in (*STOP_SPEEDS, top)]
        t.add_row(name, f"{a:g}", *(f"{1000 * x:.0f} ms" for x in times[:-1]),
                  f"{1000 * times[-1]:.0f} ms ({top:g} rad/s)")  # fmt: skip
    return t


def add_bench(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("bench", help="time the control step on this machine (see benchmarks/)")
    p.add_argument("--steps", type=int, default=100_000, help="steps per method")
    p.add_argument("--arms", default="gen3lite,panda", help="comma-separated built-in arms")
    p.add_argument(
        "--methods",
        help="comma-separated methods as in compare (default: rjm,nbm,ours,hqp,none)",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=cmd_bench)


def add_info(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``info``."""
    p = sub.add_parser("info", help="list arms, presets, methods, condition sets and options")
    p.set_defaults(func=cmd_info)

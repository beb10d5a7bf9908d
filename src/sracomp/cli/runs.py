"""Running one experiment from the command line: progress, outputs, the summary line
(shared by ``simulate`` and ``replay``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sracomp.cli.common import engines, physics_options
from sracomp.errors import SracompError

if TYPE_CHECKING:
    from rich.console import Console

    from sracomp.app.setup import Setup
    from sracomp.evaluation.experiments import RunRecord
    from sracomp.motion.trajectory import TorsoTrajectory
    from sracomp.sim.conditions import Conditions


def batch_progress(console: Console | None = None) -> Any:
    """The progress bar of a batch of runs (rich): what runs now, a bar, done of total, time."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn())  # fmt: skip
    return Progress(*columns, console=console, transient=True)


def stderr_console() -> Console:
    from rich.console import Console

    # Piped output (CI logs, make demo) gets a fixed width wide enough for the tables.
    return Console(stderr=True, width=None if sys.stderr.isatty() else 120, soft_wrap=True)


def run_and_write(
    args: argparse.Namespace,
    setup: Setup,
    traj: TorsoTrajectory,
    cond: Conditions,
    main_axis: int | None,
    header: str = "",
    home_at: float | None = None,
) -> RunRecord:
    """Run one experiment with a progress bar, write its outputs, print a summary
    (``home_at``: see :func:`~sracomp.evaluation.experiments.run_experiment`)."""
    from rich.progress import Progress

    from sracomp.evaluation.experiments import (
        CLEARANCE_BODY,
        LOG_ROWS_BUDGET,
        SUBSTEPS,
        check_duration,
        preview_reach,
        run_experiment,
    )
    from sracomp.evaluation.runs import input_faults_of, write_run
    from sracomp.io.atomic import prepare_dir

    check_duration(traj, rate=cond.rate)
    names = engines(args)
    if len(names) != 1:
        raise SracompError("--engine takes one engine here (several only for compare)")
    engine = names[0]
    physics = physics_options(args)
    if engine != "mujoco" and (physics.video or physics.view):
        raise SracompError("--video and --view need --engine mujoco")
    prepare_dir(args.out)
    if physics.video is not None:  # the video is written while the run goes, beside nothing
        video_dir = Path(physics.video.path).parent
        try:
            video_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SracompError(f"cannot create {video_dir} for --video: {exc.strerror}") from None
    console = stderr_console()
    if header:
        console.print(header, highlight=False)
    before = preview_reach(setup, traj).warning()
    if before:
        console.print(before.replace("warning:", "warning (before the run):", 1), highlight=False)
    label = f"{args.method} on {traj.name} ({cond.name}, {engine})"
    with Progress(console=console, transient=True) as bar:
        task = bar.add_task(label, total=1.0)
        rec = run_experiment(
            setup,
            args.method,
            traj,
            cond,
            seed=args.seed,
            main_axis=main_axis,
            progress=lambda f: bar.update(task, completed=f),
            engine=engine,
            physics=physics,
            home_at=home_at,
        )
    if physics.video is not None:
        for message in physics.video.messages:
            console.print(message, highlight=False)
    files = write_run(args.out, rec, figure=not args.no_figure)
    r = rec.run
    actual = (
        ""
        if r.actual_peak_speed_ratio is None
        else f", measured peak joint speed {r.actual_peak_speed_ratio:.2f} × its limit"
    )
    console.print(
        f"{label}: RMS EE error {1000 * r.rms_pos:.2f} mm, max {1000 * r.max_pos:.2f} mm, "
        f"orientation RMS {r.rms_rot_deg:.2f}°, "
        f"commanded limit violations {r.position_violations + r.velocity_violations}{actual}",
        highlight=False,
    )
    moved = [c for c in rec.clearance or [] if not c.mount_placed]
    if moved:
        source = ("the wearer (the take's own head, neck and arms)"
                  if rec.result.meta.get("clearance_body") == CLEARANCE_BODY["measured"]
                  else "a standard wearer (the head over its sweep)")  # fmt: skip
        console.print(f"clearance of the links the joints move from {source}: " + ", ".join(
                          f"{c.part} {1000 * c.distance:.0f} mm" for c in moved[:4])
                      + " (clearance in metrics.json; docs/body.md)", highlight=False)  # fmt: skip
    damper = rec.damper
    touched = rec.result.meta.get("contacts") or {}
    if touched.get("steps"):
        why = ("the working posture comes too close to the wearer; try --clearance"
               if damper is None else "the controller was keeping clear: a body part came "
               "faster than the arm could get out of its way, or the physics left the "
               "commanded path")  # fmt: skip
        console.print(f"warning: in MuJoCo the arm touched the wearer for "
                      f"{touched['seconds']:.2f} s (first at {touched['first_at_s']:.2f} s, "
                      f"{touched['first_pair']}; peak {touched['peak_normal_force_n']:.0f} N): "
                      f"{why} (docs/body.md)", highlight=False)  # fmt: skip
    if damper is not None and damper.held_s > 0.0:
        console.print(f"the wearer's clearance shaped the command for {damper.held_s:.2f} s "
                      f"(EE RMS {1000 * damper.rms_pos_held:.2f} mm then, "
                      f"{1000 * damper.rms_pos_free:.2f} mm otherwise); a link was nearer than "
                      f"the safety distance for {damper.near_s:.2f} s",
                      highlight=False)  # fmt: skip
    per_step = rec.result.meta.get("log_substeps", SUBSTEPS)
    if per_step < SUBSTEPS:
        console.print(f"a long take: the ground truth is logged {per_step}× per control step "
                      f"({SUBSTEPS}× for takes of up to {LOG_ROWS_BUDGET // SUBSTEPS:,} steps), "
                      "to keep memory in bounds", highlight=False)  # fmt: skip
    faults = input_faults_of(rec.result).summary()
    if faults:
        console.print(faults + " (input_faults in metrics.json)", highlight=False)
    after = rec.reach.warning() if rec.reach is not None else None
    if after:
        console.print(after + " (fraction_out_of_reach in metrics.json)", highlight=False)
    console.print("wrote " + ", ".join(str(f) for f in files), highlight=False)
    return rec

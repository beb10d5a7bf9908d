"""``sracomp evaluate DIR``: every recording in a folder × methods × arms → one table."""

from __future__ import annotations

import argparse
import sys
import time

from sracomp.cli.common import add_jobs_option, check_jobs, csv_list
from sracomp.errors import ConfigError, SracompError

#: What evaluate writes (all or nothing, see sracomp.evaluation.runs.commit_files).
EVALUATE_FILES = ("evaluate.md", "evaluate.json", "evaluate.png")


def add_command(sub: argparse._SubParsersAction) -> None:
    """Register ``evaluate``."""
    p = sub.add_parser(
        "evaluate",
        help="every recording in a folder × methods × arms → one table, JSON and a figure",
    )
    p.add_argument("folder", help="folder of recordings (MVNX, CSV, C3D, BVH, bags), searched "
                   "recursively")  # fmt: skip
    p.add_argument("--methods", default="none,rjm,ours,hqp", help="comma-separated methods")
    p.add_argument(
        "--arms",
        default="gen3lite",
        help="comma-separated arms: built-in names, URDF paths, or PATH.urdf:BASE:EE",
    )
    p.add_argument(
        "--conditions",
        default="recorded",
        help="recorded (each file's own samples and rate) or a built-in condition set",
    )
    p.add_argument("--mount", choices=("right", "left"), default="right", help="shoulder")
    p.add_argument("--clearance", default="", metavar="M",
                   help="the wearer's clearance of every arm, as replay's (m; default 0.08; "
                   "0: none)")  # fmt: skip
    p.add_argument("--segment", default="T8", help="MVNX segment of the torso")
    p.add_argument("--joint", help="BVH joint of the torso (default: chosen by name)")
    p.add_argument("--markers", help="C3D torso markers A,B,C")
    add_jobs_option(p)
    p.add_argument(
        "--cluster",
        metavar="ADDRESS",
        help="run on a cluster instead: tcp://HOST:PORT (a Dask scheduler) or ray://HOST:PORT",
    )
    p.add_argument("--out", default="runs/evaluate", help="output folder")
    p.add_argument("--no-figure", action="store_true", help="skip evaluate.png")
    p.set_defaults(func=cmd_evaluate)


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Run the grid, print and write the table."""
    from rich.console import Console

    from sracomp.compensation.methods import get_method
    from sracomp.evaluation import corpus
    from sracomp.io.atomic import commit_files, prepare_dir, write_json, write_text

    check_jobs(args.jobs)
    if args.cluster is not None:
        corpus.check_cluster(args.cluster)
    methods = csv_list(args.methods)
    for m in methods:
        if get_method(m).oracle:
            raise ConfigError(f"method {m!r} needs a simulated truth; evaluate replays files")
    from sracomp.app.options import RobotOptions
    from sracomp.app.setup import clearance_of

    clearance_of(RobotOptions(clearance=args.clearance))  # refused here, not in every run
    arms = [corpus.ArmSpec.parse(a) for a in csv_list(args.arms)]
    if not methods or not arms:
        raise ConfigError("--methods and --arms need at least one name each")
    prepare_dir(args.out)
    recordings, skipped = corpus.find_recordings(args.folder)
    for path, why in skipped:
        sys.stderr.write(f"skipped {path}: {why}\n")
    if not recordings:
        raise SracompError(f"no recordings (MVNX, CSV, C3D, BVH, bags) in {args.folder}")
    formats = tuple((k, getattr(args, k)) for k in ("joint", "markers") if getattr(args, k))
    jobs = [
        corpus.EvalJob(str(rec), arm, method, args.conditions, args.mount, args.segment,
                       formats=formats, clearance=args.clearance)
        for rec in recordings
        for arm in arms
        for method in methods
    ]
    console = Console(stderr=True, soft_wrap=True)
    where = args.cluster or f"{min(args.jobs, len(jobs))} process(es)"
    console.print(
        f"evaluating {len(recordings)} recording(s) × {len(arms)} arm(s) × {len(methods)} "
        f"method(s) = {len(jobs)} runs on {where}",
        highlight=False,
    )
    done = [0]

    def progress(o: corpus.EvalOutcome) -> None:
        done[0] += 1
        what = o.failed or f"RMS {1000 * o.rms_pos:.2f} mm, {o.rms_rot_deg:.2f}°"
        console.print(f"[{done[0]}/{len(jobs)}] {o.recording} {o.arm} {o.method}: {what}",
                      highlight=False)  # fmt: skip

    if args.cluster is None:  # a cluster's machines compile in their own caches
        from sracomp.app.warm import warm_arms
        from sracomp.kinematics.arm import ArmModel

        models = [ArmModel.load(a.robot, a.base_frame, a.ee_frame) for a in arms]
        warm_arms(models, lambda text: console.print(text, highlight=False), min(args.jobs, 2))
    start = time.perf_counter()
    outcomes = corpus.run_jobs(jobs, workers=args.jobs, cluster=args.cluster, progress=progress)
    wall = time.perf_counter() - start
    text = corpus.markdown(outcomes)
    meta = {"folder": str(args.folder), "methods": methods, "arms": [a.label for a in arms],
            "conditions": args.conditions, "jobs": args.jobs, "cluster": args.cluster,
            "wall_s": wall}  # fmt: skip
    data = corpus.as_json(outcomes, meta)
    files = {
        "evaluate.md": lambda p: write_text(p, text),
        "evaluate.json": lambda p: write_json(p, data),
    }
    if not args.no_figure and any(o.failed is None for o in outcomes):
        files["evaluate.png"] = lambda p: corpus.figure(outcomes, p)
    written = commit_files(args.out, files, EVALUATE_FILES)
    sys.stdout.write(text)
    console.print(
        f"{len(jobs)} runs in {wall:.1f} s; wrote {', '.join(str(p) for p in written)}",
        highlight=False,
    )
    return 0 if any(o.failed is None for o in outcomes) else 2

"""Default postures on other people's arms: found or not, search time (cold), ours' RMS.

For Gen3 lite, Panda (built in) and the arms of the ``example-robot-data`` package (UR3,
UR5, UR10, Unitree Z1, xArm7, Kinova Jaco 2, Panda; their URDFs with the base and EE frames
below), on the right shoulder with the default target: the default posture is searched with
an empty posture cache (the search's time, wall), then ``ours`` and ``rjm`` run on
``random3d`` under ``datasheet`` for ``--seeds`` seeds (RMS EE position error, mm: mean and
its 95 % interval over the seeds).

    .venv/bin/pip install example-robot-data    # data only (URDFs and meshes)
    .venv/bin/python -m benchmarks.experiments.arm_postures [--robots DIR] [--seeds 3]

``--robots``: the package's ``robots`` folder (default: the installed package's).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path


def arms(robots: Path) -> list[tuple[str, object]]:
    """(label, ArmModel): the built-in Gen3 lite and Panda, then example-robot-data's."""
    from sracomp.kinematics.arm import ArmModel
    from sracomp.kinematics.example_arms import EXAMPLE_ROBOT_DATA_ARMS

    out = [(f"{name} (built in)", ArmModel.builtin(name)) for name in ("gen3lite", "panda")]
    for name, (path, base, ee) in EXAMPLE_ROBOT_DATA_ARMS.items():
        out.append((f"{name} (erd)", ArmModel.load(str(robots / path), base, ee)))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", help="example-robot-data's robots folder")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--only", help="comma-separated labels (default: all)")
    args = ap.parse_args()
    os.environ["SRACOMP_CACHE"] = tempfile.mkdtemp(prefix="sracomp-postures-")  # cold search

    from sracomp.app.setup import Setup
    from sracomp.errors import SracompError
    from sracomp.evaluation.experiments import run_preset
    from sracomp.evaluation.stats import mean_interval_text
    from sracomp.io.posture_cache import working_posture
    from sracomp.kinematics.example_arms import robots_dir
    from sracomp.kinematics.mount import Mount
    from sracomp.sim.conditions import CONDITIONS

    robots = Path(args.robots) if args.robots else robots_dir()
    if robots is None:
        sys.exit("example-robot-data is not installed: pip install example-robot-data, or --robots")
    conditions = CONDITIONS["datasheet"]
    mount = Mount.preset("right")
    only = set(args.only.split(",")) if args.only else None
    print(f"{'arm':22s} {'dof':>3s} {'found':>6s} {'search s':>8s} {'target (m, Σ_H)':>22s} "
          f"{'margin':>6s} {'σ_worst':>7s} {'ours mm':>16s} {'rjm mm':>16s}")  # fmt: skip
    for label, arm in arms(robots):
        if only is not None and label.split()[0] not in only:
            continue
        notes: list[str] = []
        t0 = time.perf_counter()
        try:
            posture = working_posture(arm, mount, progress=notes.append)
        except SracompError as exc:
            dt = time.perf_counter() - t0
            print(f"{label:22s} {arm.n:3d} {'no':>6s} {dt:8.2f}  {' '.join(str(exc).split())}")
            continue
        dt = time.perf_counter() - t0
        setup = Setup.create(arm, mount, posture.q, target=posture.target_h)
        cells = []
        for method in ("ours", "rjm"):
            rms = [
                1000 * run_preset(setup, method, "random3d", conditions, seed=seed).run.rms_pos
                for seed in range(args.seeds)
            ]
            cells.append(mean_interval_text(rms))
        target = ",".join(f"{v:.2f}" for v in posture.target_h)
        print(f"{label:22s} {arm.n:3d} {'yes':>6s} {dt:8.2f} {target:>22s} "
              f"{posture.limit_margin:6.2f} {posture.worst_sigma_position:7.3f} "
              f"{cells[0]:>16s} {cells[1]:>16s}", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())

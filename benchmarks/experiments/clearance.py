"""The wearer's clearance over whole runs, at the default posture and at a clearance posture.

Usage: python -m benchmarks.experiments.clearance [--clearance 0.08] [--method ours]
       [--presets random3d,random6d,lean,twist] [--conditions datasheet,paper] [--seed 0]
       [--arms gen3lite,PATH.urdf:BASE:EE,…] [--example-arms]

Issue 37: each arm (default the Gen3 lite; ``--example-arms`` adds Panda, UR5 and xArm7 from
example-robot-data) on the right shoulder, its working posture searched as today and with
``--clearance`` (``sracomp.io.posture_cache.working_posture(…, clearance=…)``), each run on the
presets under the conditions and on the real takes of ``../shared/fixtures/real`` that carry
the torso (the dancer, the MVN v4 take; the walk is out of reach). The arm and the standard
body both ride on T8, so the clearance of the links the joints move from the head's sweep, the
neck, the trunk and the shoulder support is a function of the joints alone: each run's own
index (``RunRecord.clearance``, :func:`sracomp.body.clearance.run_clearance` on its rows at
60 Hz; the smallest per body part, mm). Prints a Markdown table with the EE position RMS
beside it.
"""

from __future__ import annotations

import numpy as np

from benchmarks import common
from sracomp.app.setup import Setup
from sracomp.body.keep_clear import KeepClear
from sracomp.errors import SracompError
from sracomp.evaluation.corpus import ArmSpec
from sracomp.evaluation.experiments import RunRecord, run_experiment, run_take
from sracomp.io.posture_cache import working_posture
from sracomp.io.recordings import load_recording
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions

REAL = ("dancer_xsens_positions.csv", "upper_body_mvn2019.mvnx")


def moved(rec: RunRecord) -> dict[str, float]:
    """The run's smallest distance (m) per body part of the links the joints move."""
    return {c.part: c.distance for c in rec.clearance or [] if not c.mount_placed}


def main() -> None:
    parser = common.parser(__doc__, presets="random3d,random6d,lean,twist",
                           conditions="datasheet,paper")  # fmt: skip
    parser.add_argument("--clearance", type=float, default=0.08, help="asked clearance (m)")
    parser.add_argument("--method", default="ours")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--arms", default="gen3lite", help="built-in names or PATH.urdf:BASE:EE")
    parser.add_argument("--example-arms", action="store_true",
                        help="also Panda, UR5 and xArm7 from example-robot-data")  # fmt: skip
    args = parser.parse_args()
    specs = [ArmSpec.parse(a) for a in args.arms.split(",")]
    if args.example_arms:
        from sracomp.kinematics.example_arms import EXAMPLE_ROBOT_DATA_ARMS, urdf

        specs += [ArmSpec(str(urdf(name)), *EXAMPLE_ROBOT_DATA_ARMS[name][1:])
                  for name in EXAMPLE_ARMS]  # fmt: skip
    print(f"{args.method}, seed {args.seed}; clearance of the moved links (mm; head: its sweep)")
    for spec in specs:
        arm = (ArmModel.builtin(spec.robot) if spec.base_frame is None
               else ArmModel.load(spec.robot, spec.base_frame, spec.ee_frame))  # fmt: skip
        print(f"\n## {spec.label}")
        one_arm(args, arm, Mount.preset("right"))


#: The example-robot-data arms of docs/beyond-paper.md's evaluate.
EXAMPLE_ARMS = ("panda", "ur5", "xarm7")


def one_arm(args, arm: ArmModel, mount: Mount) -> None:
    """The two postures' tables of one arm."""
    keep = KeepClear.standard(arm, mount, 0.0)  # the posture's own clearance, at q0
    parts = ["head", "neck", "trunk", "support"]
    for label, clearance in (("default posture", 0.0), (f"--clearance {args.clearance:g}",
                                                         args.clearance)):  # fmt: skip
        try:
            posture = working_posture(arm, mount, clearance=clearance)
        except SracompError as exc:
            print(f"\n### {arm.name}, {label}: {exc}")
            continue
        setup = Setup.create(arm, mount, posture.q)
        print(f"\n### {arm.name}, {label}: target {np.round(posture.target_h, 3).tolist()} m, "
              f"at q0 {1000 * keep.smallest(posture.q):.0f} mm from the nearest kept-clear part"
              + (f"\n\n{posture.note}" if posture.note else ""))  # fmt: skip
        print("\n| run | EE RMS mm | " + " | ".join(f"{p} mm" for p in parts) + " |")
        print("|---|---|" + "---|" * len(parts))
        runs = []
        for preset in args.presets.split(","):
            for cname in args.conditions.split(","):
                rec = run_experiment(setup, args.method, make_trajectory(preset),
                                     get_conditions(cname), seed=args.seed)  # fmt: skip
                runs.append((f"{preset}, {cname}", rec))
        for name in REAL:
            traj, _ = load_recording(str(common.REAL_TAKES / name), "T8", {})
            rec = run_take(setup, args.method, traj)
            runs.append((name, rec))
        for name, rec in runs:
            m = moved(rec)
            print(f"| {name} | {1000 * rec.run.rms_pos:.2f} | "
                  + " | ".join(f"{1000 * m[p]:.0f}" if p in m else "–" for p in parts) + " |",
                  flush=True)  # fmt: skip


if __name__ == "__main__":
    main()

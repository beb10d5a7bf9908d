"""MuJoCo's contacts between the arm and the wearer: the default posture against --clearance.

Usage: python -m benchmarks.experiments.wearer_contacts [--clearance 0.08] [--methods ours,rjm]
       [--presets ud,lr,fb,random3d] [--conditions paper,datasheet]

Issue 37: the Gen3 lite on the right shoulder in MuJoCo with contacts on (the default), its
links against the standard 1.75 m wearer with the head at rest (``sim/mujoco_model.py``), on
the presets and the real takes of ``../shared/fixtures/real`` (the walker of ``walk.bvh`` leaves
the reach: the arm chases past her head). Per run: the physics steps with a contact, the
seconds, the peak normal force and the first pair, and the EE RMS — at the default working
posture, and with ``--clearance`` (its posture and the controller's ``keep_clear``). Seed 0
(the contact counts are the posture's, not the noise's).
"""

from __future__ import annotations

import dataclasses

from benchmarks import common
from sracomp.app.setup import Setup
from sracomp.evaluation.experiments import RunRecord, run_experiment, run_take
from sracomp.io.posture_cache import working_posture
from sracomp.io.recordings import load_recording
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions

REAL = ("dancer_xsens_positions.csv", "upper_body_mvn2019.mvnx", "walk.bvh")


def cells(rec: RunRecord) -> str:
    """EE RMS, contact steps, seconds, peak force, first pair."""
    c = rec.result.meta["contacts"]
    first = f"{c['first_pair']} at {c['first_at_s']:.2f} s" if c["steps"] else "–"
    return (f"{1000 * rec.run.rms_pos:.2f} | {c['steps']} | {c['seconds']:.2f} | "
            f"{c['peak_normal_force_n']:.0f} | {first}")  # fmt: skip


def main() -> None:
    parser = common.parser(__doc__, presets="ud,lr,fb,random3d", conditions="paper,datasheet",
                           methods="ours,rjm")  # fmt: skip
    parser.add_argument("--clearance", type=float, default=0.08, help="asked clearance (m)")
    args = parser.parse_args()
    arm, mount = ArmModel.builtin("gen3lite"), Mount.preset("right")
    default = Setup.create(arm, mount, working_posture(arm, mount).q)
    clear = working_posture(arm, mount, clearance=args.clearance)
    config = dataclasses.replace(default.controller, keep_clear=True)
    kept = Setup.create(arm, mount, clear.q, config)
    takes = [(name, load_recording(str(common.REAL_TAKES / name), "T8", {})[0]) for name in REAL]
    for method in args.methods.split(","):
        for label, setup in (("default posture", default),
                             (f"--clearance {args.clearance:g}", kept)):  # fmt: skip
            print(f"\n### {method}, {label}\n")
            print("| run | EE RMS mm | contact steps | contact s | peak N | first |")
            print("|---|---|---|---|---|---|")
            for preset in filter(None, args.presets.split(",")):  # --presets "": the takes only
                for cname in args.conditions.split(","):
                    rec = run_experiment(setup, method, make_trajectory(preset),
                                         get_conditions(cname), engine="mujoco")  # fmt: skip
                    print(f"| {preset}, {cname} | {cells(rec)} |", flush=True)
            for name, traj in takes:
                rec = run_take(setup, method, traj, engine="mujoco")
                print(f"| {name} | {cells(rec)} |", flush=True)


if __name__ == "__main__":
    main()

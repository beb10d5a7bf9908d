"""The working posture searched for the torso's rotation too: today's posture against
``--posture-rotation`` side by side.

Usage: python -m benchmarks.experiments.rotation_posture [--rotation 15] [--methods ours,rjm,oracle]
       [--presets ud,lr,fb,random3d,sway,lean,twist,random6d] [--conditions datasheet,paper]
       [--seeds 3] [--arms gen3lite,PATH.urdf:BASE:EE,…]

Issue 37 (posture, item 2): on ``random6d`` every method — the oracle included — lost the EE's
orientation (5.9° RMS) at the default posture of the Gen3 lite, whose search checks the torso's
translations only. ``--posture-rotation`` adds the torso turned ±``--rotation`` degrees about
each axis of Σ_H, the EE's whole pose held, and scores the whole Jacobian's conditioning there
(``kinematics/posture.py``). Each arm on the right shoulder, both postures, each method on the
presets under the conditions over the seeds and on the real takes of ``../shared/fixtures/real``
(the dancer, the MVN v4 take): EE position RMS (mean ± 95 % interval over the seeds), EE
orientation RMS and the head's clearance (the links the joints move; the standard head sweep on
the presets, the wearer's measured head on the real takes), and the postures' conditioning.
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks import common
from sracomp.app.setup import Setup
from sracomp.evaluation.corpus import ArmSpec
from sracomp.evaluation.experiments import RunRecord, run_experiment, run_take
from sracomp.evaluation.stats import mean_interval_text
from sracomp.io.posture_cache import working_posture
from sracomp.io.recordings import load_recording
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.posture import posture_report
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions

REAL = ("dancer_xsens_positions.csv", "upper_body_mvn2019.mvnx")


def head(recs: list[RunRecord]) -> str:
    """The smallest head clearance of the moved links over the records (mm)."""
    d = min((c.distance for r in recs for c in r.clearance or []
             if c.part == "head" and not c.mount_placed), default=math.inf)  # fmt: skip
    return f"{1000 * d:.0f}" if math.isfinite(d) else "–"


def cells(recs: list[RunRecord]) -> str:
    """EE position RMS over the seeds, orientation RMS (mean), head clearance."""
    pos = mean_interval_text([1000 * r.run.rms_pos for r in recs])
    rot = np.mean([r.run.rms_rot_deg for r in recs])
    return f"{pos} | {rot:.2f} | {head(recs)}"


def main() -> None:
    parser = common.parser(__doc__, presets="ud,lr,fb,random3d,sway,lean,twist,random6d",
                           conditions="datasheet,paper", methods="ours,rjm,oracle",
                           seeds=3)  # fmt: skip
    parser.add_argument("--rotation", type=float, default=15.0, help="rotation excursion (deg)")
    parser.add_argument("--arms", default="gen3lite", help="built-in names or PATH.urdf:BASE:EE")
    args = parser.parse_args()
    mount = Mount.preset("right")
    rotation = math.radians(args.rotation)
    takes = [(n, load_recording(str(common.REAL_TAKES / n), "T8", {})[0]) for n in REAL]
    for spec in (ArmSpec.parse(a) for a in args.arms.split(",")):
        arm = spec.load()
        today = working_posture(arm, mount)
        turned = working_posture(arm, mount, rotation=rotation)
        print(f"\n## {spec.label}, right shoulder\n")
        for label, rep in (("today's posture", today), (f"--posture-rotation {args.rotation:g}",
                                                        turned)):  # fmt: skip
            checked = posture_report(arm, mount, rep.q, rep.target_h, rep.excursion, rotation)
            print(f"- {label}: q0 {np.round(rep.q, 3).tolist()} rad; worst over ±10 cm and "
                  f"±{args.rotation:g}°: σ_min(J_Mv) {checked.worst_sigma_position:.3f}, "
                  f"σ_min(J) {checked.worst_sigma_full:.3f} m/rad, joint margin "
                  f"{checked.worst_limit_margin:.2f} rad")  # fmt: skip
        setups = (Setup.create(arm, mount, today.q), Setup.create(arm, mount, turned.q))
        print(f"\nEE position RMS mm (mean ± 95 % over seeds 0–{args.seeds - 1}) | orientation "
              f"RMS ° | head clearance mm — today's posture, then --posture-rotation "
              f"{args.rotation:g}\n")
        print("| method | run | pos mm | rot ° | head mm | pos mm | rot ° | head mm |")
        print("|---|---|---|---|---|---|---|---|")
        for method in args.methods.split(","):
            for preset in args.presets.split(","):
                for cname in args.conditions.split(","):
                    row = [cells([run_experiment(s, method, make_trajectory(preset),
                                                 get_conditions(cname), seed=seed)
                                  for seed in range(args.seeds)]) for s in setups]  # fmt: skip
                    print(f"| {method} | {preset}, {cname} | {row[0]} | {row[1]} |", flush=True)
            for name, traj in takes:
                row = [cells([run_take(s, method, traj, seed=0)]) for s in setups]
                print(f"| {method} | {name} | {row[0]} | {row[1]} |", flush=True)


if __name__ == "__main__":
    main()

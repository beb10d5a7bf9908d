"""The wearer's clearance over whole runs: the default posture, a clearance posture, and a
clearance posture with the controller keeping clear.

Usage: python -m benchmarks.experiments.clearance [--clearance 0.08] [--methods ours,rjm]
       [--presets random3d,random6d,lean,twist] [--conditions datasheet,paper] [--seeds 3]
       [--arms gen3lite,PATH.urdf:BASE:EE,…] [--example-arms]

Issue 37: each arm (default the Gen3 lite; ``--example-arms`` adds Panda, UR5 and xArm7 from
example-robot-data) on the right shoulder, in three set-ups side by side: its working posture
as today (no body), the posture searched with ``--clearance`` but the controller unaware of
the body, and ``--clearance`` as the option now does it — that posture *and* the controller's
velocity dampers (``keep_clear``, ``compensation/keep_clear.py``). Each method runs on the
presets under the conditions over the seeds, and on the real takes of ``../shared/fixtures/
real`` (the dancer, the MVN v4 take, and the walker of ``walk.bvh``, who leaves every arm's
reach: the arm chases past her head at its limits), whose measured head, neck and arms replace
the standard body's there in the index, and join it in the controller (the head's sweep
kept). Each run's own clearance index (``RunRecord.clearance``; the smallest per body part
over the seeds, mm). Prints a Markdown table per arm and method: EE position RMS (mean ± 95 %
interval over the seeds) and the clearances, and for the dampers the share of the evaluated
time they shaped the command.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from benchmarks import common
from sracomp.app.setup import Setup
from sracomp.body.keep_clear import KeepClear
from sracomp.compensation.options import ControllerConfig
from sracomp.errors import SracompError
from sracomp.evaluation.corpus import ArmSpec
from sracomp.evaluation.experiments import RunRecord, run_experiment, run_take
from sracomp.evaluation.stats import mean_interval_text
from sracomp.io.posture_cache import working_posture
from sracomp.io.recordings import load_recording
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions

REAL = ("dancer_xsens_positions.csv", "upper_body_mvn2019.mvnx", "walk.bvh")


def moved(rec: RunRecord) -> dict[str, float]:
    """The run's smallest distance (m) per body part of the links the joints move."""
    return {c.part: c.distance for c in rec.clearance or [] if not c.mount_placed}


def main() -> None:
    parser = common.parser(__doc__, presets="random3d,random6d,lean,twist",
                           conditions="datasheet,paper", methods="ours,rjm",
                           seeds=3)  # fmt: skip
    parser.add_argument("--clearance", type=float, default=0.08, help="asked clearance (m)")
    parser.add_argument("--safety-distance", type=float, default=None,
                        help="keep_clear's body_safety_distance d_s (m; default the option's)")
    parser.add_argument("--arms", default="gen3lite", help="built-in names or PATH.urdf:BASE:EE")
    parser.add_argument("--example-arms", action="store_true",
                        help="also Panda, UR5 and xArm7 from example-robot-data")  # fmt: skip
    args = parser.parse_args()
    specs = [ArmSpec.parse(a) for a in args.arms.split(",")]
    if args.example_arms:
        from sracomp.kinematics.example_arms import EXAMPLE_ROBOT_DATA_ARMS, urdf

        specs += [ArmSpec(str(urdf(name)), *EXAMPLE_ROBOT_DATA_ARMS[name][1:])
                  for name in EXAMPLE_ARMS]  # fmt: skip
    print(f"seeds 0–{args.seeds - 1}; clearance of the moved links (mm, the smallest over the "
          "seeds; on the presets the standard body, the head over its sweep; on the real takes "
          "the wearer's own head, neck and arms as measured)")
    for spec in specs:
        arm = spec.load()
        print(f"\n## {spec.label}")
        one_arm(args, arm, Mount.preset("right"))


#: The example-robot-data arms of docs/beyond-paper.md's evaluate.
EXAMPLE_ARMS = ("panda", "ur5", "xarm7")
#: The body parts tabled.
PARTS = ("head", "neck", "trunk", "support", "arms")


def set_ups(args, arm: ArmModel, mount: Mount) -> list[tuple[str, Setup]]:
    """The three set-ups of the module docstring (those whose posture exists)."""
    keep = KeepClear.standard(arm, mount, 0.0)  # the posture's own clearance, at q0
    out = []
    for label, clearance in (("default posture", 0.0), (f"--clearance {args.clearance:g}",
                                                         args.clearance)):  # fmt: skip
        try:
            posture = working_posture(arm, mount, clearance=clearance)
        except SracompError as exc:
            print(f"\n{arm.name}, {label}: {exc}")
            continue
        print(f"\n{arm.name}, {label}: target {np.round(posture.target_h, 3).tolist()} m, at q0 "
              f"{1000 * keep.smallest(posture.q):.0f} mm from the nearest kept-clear part"
              + (f"; {posture.note}" if posture.note else ""))  # fmt: skip
        if clearance == 0.0:
            out.append((label, Setup.create(arm, mount, posture.q)))
            continue
        out.append((f"{label}, posture only", Setup.create(arm, mount, posture.q)))
        config = dataclasses.replace(ControllerConfig(), keep_clear=True)
        if args.safety_distance is not None:
            config = dataclasses.replace(config, body_safety_distance=args.safety_distance)
            label = f"{label}, d_s {args.safety_distance:g} m"
        out.append((f"{label} (posture + keep_clear)", Setup.create(arm, mount, posture.q,
                                                                    config)))  # fmt: skip
    return out


def runs_of(args, setup: Setup, method: str) -> list[tuple[str, list[RunRecord]]]:
    """Every run of ``method`` on ``setup``: (name, the seeds' records)."""
    runs = []
    for preset in args.presets.split(","):
        for cname in args.conditions.split(","):
            recs = [run_experiment(setup, method, make_trajectory(preset), get_conditions(cname),
                                   seed=seed) for seed in range(args.seeds)]  # fmt: skip
            runs.append((f"{preset}, {cname}", recs))
    for name in REAL:
        traj, _ = load_recording(str(common.REAL_TAKES / name), "T8", {})
        runs.append((name, [run_take(setup, method, traj, seed=0)]))
    return runs


def row(name: str, recs: list[RunRecord]) -> str:
    """One table row: EE RMS over the seeds, the smallest clearance per part, the dampers'
    share of the time and the EE RMS while they acted."""
    ee = mean_interval_text([1000 * r.run.rms_pos for r in recs])
    parts = [min((moved(r).get(p, np.inf) for r in recs), default=np.inf) for p in PARTS]
    cells = [f"{1000 * d:.0f}" if np.isfinite(d) else "–" for d in parts]
    damped = [r.damper for r in recs if r.damper is not None]
    if damped:
        length = [r.result.t[-1] - r.result.meta.get("evaluation_from_s", 0.0) for r in recs]
        share = np.mean([d.held_s / span for d, span in zip(damped, length, strict=True)])
        held = [1000 * d.rms_pos_held for d in damped if np.isfinite(d.rms_pos_held)]
        cells += [f"{100 * share:.0f} %", f"{np.mean(held):.2f}" if held else "–"]
    else:
        cells += ["–", "–"]
    return f"| {name} | {ee} | " + " | ".join(cells) + " |"


def one_arm(args, arm: ArmModel, mount: Mount) -> None:
    """The tables of one arm: per method, every set-up's runs."""
    setups = set_ups(args, arm, mount)
    for method in args.methods.split(","):
        for label, setup in setups:
            print(f"\n### {arm.name}, {method}, {label}\n")
            print("| run | EE RMS mm | " + " | ".join(f"{p} mm" for p in PARTS)
                  + " | dampers acted | EE RMS then mm |")  # fmt: skip
            print("|---|---|" + "---|" * (len(PARTS) + 2))
            for name, recs in runs_of(args, setup, method):
                print(row(name, recs), flush=True)


if __name__ == "__main__":
    main()

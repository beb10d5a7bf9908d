"""The reach check (distance and pose IK) on the presets, the real takes and rolled trunks:
the fraction of samples out of reach (position, orientation) and the time it took.

Usage: python -m benchmarks.timing.reach_check [--robots gen3lite,panda] [--json OUT.json]

Run it on two checkouts to compare two versions of the check: the same fractions (or fewer
samples out: a found posture is verified by forward kinematics) and the total time. Each case
is :func:`sracomp.evaluation.experiments.preview_reach` (the check ``simulate``/``replay`` run
before the first step) with the arm's shipped working posture on the right shoulder, or, for
the trunk rolled 40°, 80° and 120° about its forward axis over 60 samples,
:func:`sracomp.kinematics.reach.pose_out_of_reach`.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from sracomp.app.setup import Setup
from sracomp.evaluation.experiments import preview_reach
from sracomp.io.recordings import load_recording
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.reach import pose_out_of_reach
from sracomp.motion.presets import PRESETS, make_trajectory
from sracomp.spatial import matrix_to_quat, rpy_to_matrix

REAL = Path(__file__).resolve().parents[3] / "shared" / "fixtures" / "real"
TAKES = ("dancer_xsens_positions.csv", "upper_body_mvn2019.mvnx", "walk.bvh")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robots", default="gen3lite,panda")
    p.add_argument("--json", help="write the fractions here")
    args = p.parse_args()
    out: dict[str, tuple[float, float]] = {}
    spent = 0.0
    for robot in args.robots.split(","):
        setup = Setup.create(ArmModel.builtin(robot), Mount.preset("right"))
        trajs = [make_trajectory(n) for n in PRESETS]
        trajs += [load_recording(str(REAL / f), "T8")[0] for f in TAKES if (REAL / f).exists()]
        for tr in trajs:
            t0 = time.perf_counter()
            r = preview_reach(setup, tr)
            spent += time.perf_counter() - t0
            out[f"{robot}/{tr.name}"] = (round(r.fraction_out, 4),
                                         round(r.fraction_orientation_out, 4))  # fmt: skip
        arm, mount, q0 = setup.arm, setup.mount, setup.q0
        s = np.linspace(0.0, 1.0, 60)
        p_t = np.column_stack((0 * s, 0 * s, 1.3 + 0 * s))
        ee_b, ee_r = arm.fk(q0)
        ee_p, ee_rw = mount.ee_in_world(p_t[0], np.eye(3), ee_b, ee_r)
        for deg in (40, 80, 120):
            q_t = np.array([matrix_to_quat(rpy_to_matrix(math.radians(deg) * k, 0.0, 0.0))
                            for k in s])  # fmt: skip
            t0 = time.perf_counter()
            pos, rot = pose_out_of_reach(arm, mount, q0, p_t, q_t, ee_p, ee_rw)
            spent += time.perf_counter() - t0
            out[f"{robot}/roll{deg}"] = (round(float(pos.mean()), 4), round(float(rot.mean()), 4))
    print("| case | position out | orientation out |\n|---|---|---|")
    for k, (a, b) in out.items():
        print(f"| {k} | {100 * a:.1f} % | {100 * b:.1f} % |")
    print(f"{len(out)} checks in {spent:.1f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

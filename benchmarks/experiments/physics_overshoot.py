"""Actual joint speed in MuJoCo under the paper's 0.1 rad/s limit: how far the joints overshoot.

Usage: python -m benchmarks.experiments.physics_overshoot [--out runs/overshoot] [--seeds 10]
       [--methods rjm,ours,hqp] [--presets random3d,fb]

Every command respects the limit; the simulated joints follow it through their servo. This
measures the peak of |actual joint speed| / limit (the issue's "actual peak joint speed
ratio", target ≤ 1.05 for ``ours``), the number of logged rows above 1.05× and the RMS EE
position error (mm, from the homing target), mean ± 95 % interval over the seeds, for both
servos (``stiff``: 40 / 200 Hz position / velocity loops, ``realistic``: 8 / 40 Hz) with the
drive ramping each command change at the arm's acceleration limit (the default) and with
commands applied as steps (``accel_limit = inf``, what the simulator did before), and ramped
with the set-point's torque fed forward through the joint-space inertia (``feedforward``,
the ``model`` servo). Writes
``overshoot.md``; prints it.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from benchmarks import common
from sracomp.evaluation.experiments import PhysicsOptions, run_experiment
from sracomp.evaluation.runs import write_report
from sracomp.evaluation.stats import mean_interval_text
from sracomp.motion.presets import make_trajectory
from sracomp.sim import mujoco_sim
from sracomp.sim.conditions import get_conditions

#: The drives compared: the set-point ramped at the arm's acceleration limit, or not at all,
#: and ramped with the set-point's torque fed forward through M(q) (``Servo.feedforward``;
#: the ``model`` servo is ``realistic`` ramped+ff).
DRIVES = {
    "ramped": {"accel_limit": None},
    "steps": {"accel_limit": math.inf},
    "ramped+ff": {"accel_limit": None, "feedforward": True},
}


def main() -> None:
    parser = common.parser(
        __doc__, out="runs/overshoot", seeds=10, methods="rjm,ours,hqp", presets="random3d,fb"
    )
    args = parser.parse_args()
    setup = common.default_setup()
    paper = get_conditions("paper")
    parts = [
        "# Actual joint speed in MuJoCo, paper conditions (0.1 rad/s)",
        "",
        f"`python -m benchmarks.experiments.physics_overshoot` (seeds 0–{args.seeds - 1}, "
        "mean ± 95 % "
        "interval): peak |actual speed| / limit, logged rows above 1.05× (of ~6 000–9 000), "
        "RMS EE position error (mm).",
        "",
        "| servo | drive | preset | method | peak / limit | rows > 1.05 | RMS mm |",
        "|---|---|---|---|---|---|---|",
    ]
    start = time.perf_counter()
    for servo_name in ("stiff", "realistic"):
        for ramp_name, drive in DRIVES.items():
            servo = dataclasses.replace(mujoco_sim.SERVOS[servo_name], **drive)
            for preset in args.presets.split(","):
                traj = make_trajectory(preset)
                for method in args.methods.split(","):
                    peak, rows, rms = [], [], []
                    for seed in range(args.seeds):
                        rec = run_experiment(setup, method, traj, paper, seed=seed,
                                             engine="mujoco",
                                             physics=PhysicsOptions(servo=servo))  # fmt: skip
                        ratio = np.abs(rec.result.qvel_actual) / rec.result.limits.velocity
                        peak.append(float(ratio.max()))
                        rows.append(float(np.sum(ratio.max(axis=1) > 1.05)))
                        rms.append(1000.0 * rec.run.rms_pos)
                    parts.append(
                        f"| {servo_name} | {ramp_name} | {preset} | {method} | "
                        f"{mean_interval_text(peak, '.3f')} (max {max(peak):.3f}) | "
                        f"{mean_interval_text(rows, '.0f')} | {mean_interval_text(rms)} |"
                    )
                    print(parts[-1], flush=True)
    parts += ["", f"{time.perf_counter() - start:.0f} s."]
    print(write_report(args.out, "overshoot.md", parts), end="")


if __name__ == "__main__":
    main()

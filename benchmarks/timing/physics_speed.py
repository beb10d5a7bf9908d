"""Simulation speed (simulated seconds per wall second): kinematic vs MuJoCo, side by side.

Usage: python -m benchmarks.timing.physics_speed [--preset random3d] [--methods rjm,ours] [--json]

Every method runs the same preset under datasheet conditions on both engines (MuJoCo with both
servo models, physics at 1 kHz); best of ``--repeat`` runs.
"""

from __future__ import annotations

import json
import time

from benchmarks import common
from sracomp.evaluation.experiments import PhysicsOptions, run_preset
from sracomp.evaluation.latency import cpu_model
from sracomp.sim.conditions import get_conditions


def main() -> None:
    parser = common.parser(__doc__, methods="none,rjm,ours")
    parser.add_argument("--preset", default="random3d")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    setup = common.default_setup()
    cond = get_conditions("datasheet")
    rows = []
    for method in args.methods.split(","):
        for engine, servo in (("kinematic", None), ("mujoco", "stiff"), ("mujoco", "realistic")):
            best = float("inf")
            for _ in range(args.repeat):
                start = time.perf_counter()
                rec = run_preset(
                    setup,
                    method,
                    args.preset,
                    cond,
                    engine=engine,
                    physics=PhysicsOptions(servo=servo or "realistic"),
                )
                best = min(best, time.perf_counter() - start)
            simulated = float(rec.result.t[-1])
            rows.append(
                {
                    "method": method,
                    "engine": engine,
                    "servo": servo,
                    "simulated_s": simulated,
                    "wall_s": best,
                    "sim_s_per_wall_s": simulated / best,
                    "rms_mm": 1000 * rec.run.rms_pos,
                }
            )
    if args.json:
        print(json.dumps({"cpu": cpu_model(), "preset": args.preset, "rows": rows}, indent=2))
        return
    print(f"{args.preset}, datasheet conditions, best of {args.repeat}; CPU {cpu_model()}")
    print(
        f"{'method':8s} {'engine':10s} {'servo':10s} {'wall s':>7s} {'sim s/wall s':>13s} "
        f"{'RMS mm':>7s}"
    )
    for r in rows:
        print(
            f"{r['method']:8s} {r['engine']:10s} {r['servo'] or '-':10s} {r['wall_s']:7.2f} "
            f"{r['sim_s_per_wall_s']:13.1f} {r['rms_mm']:7.2f}"
        )


if __name__ == "__main__":
    main()

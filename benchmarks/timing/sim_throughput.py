"""Kinematic simulator throughput: control steps per second, per method, side by side.

Usage: python -m benchmarks.timing.sim_throughput [--preset random3d] [--repeat 3] [--json]

Each method runs the same preset under the same conditions; the best of ``--repeat`` runs is
reported (the machine is shared and noisy, so only the ratios measured in one run mean much).
"""

from __future__ import annotations

import json
import platform
import time

from benchmarks import common
from sracomp.evaluation.experiments import run_preset
from sracomp.evaluation.latency import cpu_model
from sracomp.sim.conditions import get_conditions


def main() -> None:
    parser = common.parser(__doc__, conditions="datasheet", methods="none,nbm,rjm,oracle")
    parser.add_argument("--preset", default="random3d")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args()

    setup = common.default_setup()
    cond = get_conditions(args.conditions)
    rows = []
    for method in args.methods.split(","):
        best = float("inf")
        for _ in range(args.repeat):
            start = time.perf_counter()
            rec = run_preset(setup, method, args.preset, cond)
            best = min(best, time.perf_counter() - start)
        res = rec.result
        steps = res.control_t.shape[0]
        rows.append(
            {
                "method": method,
                "control_steps": steps,
                "truth_rows": res.t.shape[0],
                "wall_s": best,
                "steps_per_s": steps / best,
                "sim_s_per_wall_s": float(res.t[-1]) / best,
            }
        )
    base = rows[0]["steps_per_s"]
    for row in rows:
        row["relative_to_first"] = row["steps_per_s"] / base
    info = {"cpu": cpu_model(), "python": platform.python_version()}
    if args.json:
        print(json.dumps({"machine": info, "preset": args.preset, "rows": rows}, indent=2))
        return
    print(f"preset {args.preset}, {args.conditions} conditions, best of {args.repeat}; {info}")
    print(
        f"{'method':8s} {'steps':>6s} {'wall s':>7s} {'steps/s':>9s} {'sim s/wall s':>13s} "
        f"{'vs first':>8s}"
    )
    for r in rows:
        print(
            f"{r['method']:8s} {r['control_steps']:6d} {r['wall_s']:7.3f} {r['steps_per_s']:9.0f} "
            f"{r['sim_s_per_wall_s']:13.1f} {r['relative_to_first']:8.2f}"
        )


if __name__ == "__main__":
    main()

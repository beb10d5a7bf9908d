"""Command chatter under saturation: how often the joint command swings back and forth.

Usage: python -m benchmarks.experiments.command_chatter [--presets fb,random3d,sway,lean]
       [--seeds 1] [--methods hqp,oracle_rts] [--holds 0,0.05,0.1,0.2]

Counts, per run, the *alternations* of the joint command: two consecutive changes of one
joint's command (from one control period to the next) of opposite sign, each larger than
0.02 rad/s — the command swinging between the edges of its acceleration window rather than
following the motion. Under the paper's 0.1 rad/s limit the bounded solver's saturation gain
(``k_p_saturated``) could alternate with the full K_P from one period to the next;
``k_p_saturated_hold`` holds it. ``ours`` runs once per ``--holds`` value (s; 0: no hold),
the other methods as they are; paper conditions, RMS EE position (mm) and orientation (°)
error beside the count, summed over the seeds. Prints a Markdown table.
"""

from __future__ import annotations

import numpy as np

from benchmarks import common
from sracomp.compensation.methods import MethodSpec, get_method
from sracomp.evaluation.experiments import run_many
from sracomp.evaluation.indices import successive_commands
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions

STEP = 0.02  # rad/s: a command change smaller than this is not counted


def alternations(t: np.ndarray, qdot: np.ndarray) -> int:
    """Alternations in a logged command (rows: log samples, the command held between
    arrivals): consecutive per-period changes of opposite sign, both above :data:`STEP`."""
    d = np.diff(successive_commands(t, qdot)[1], axis=0)
    big = np.abs(d) > STEP
    return int(np.sum((d[1:] * d[:-1] < 0.0) & big[1:] & big[:-1]))


def with_hold(ours: MethodSpec, hold: float) -> MethodSpec:
    """``ours`` with ``k_p_saturated_hold = hold`` (s)."""
    overrides = (*ours.overrides, ("k_p_saturated_hold", hold))
    return MethodSpec(f"ours, hold {hold:g} s", ours.description, overrides)


def main() -> None:
    parser = common.parser(
        __doc__, presets="fb,random3d,sway,lean", seeds=1, methods="hqp,oracle_rts", jobs=True
    )
    parser.add_argument("--holds", default="0,0.05,0.1,0.2")
    args = parser.parse_args()
    setup = common.default_setup()
    paper = get_conditions("paper")
    ours = get_method("ours")
    holds = [float(h) for h in args.holds.split(",")]
    specs = [with_hold(ours, h) for h in holds]
    specs += [get_method(m) for m in args.methods.split(",") if m]
    print(f"paper conditions, seeds 0–{args.seeds - 1}; alternations > {STEP} rad/s")
    print("\n| preset | method | RMS mm | rot ° | alternations |\n|---|---|---|---|---|")
    presets = args.presets.split(",")
    trajs = {p: make_trajectory(p) for p in presets}
    items = [(setup, spec, trajs[p], paper, s) for p in presets for spec in specs
             for s in range(args.seeds)]  # fmt: skip
    records = iter(run_many(items, max(1, args.jobs)))
    for preset in presets:
        for spec in specs:
            runs = [next(records) for _ in range(args.seeds)]  # the items' order
            rms = np.mean([1000.0 * r.run.rms_pos for r in runs])
            rot = np.mean([r.run.rms_rot_deg for r in runs])
            count = sum(alternations(r.result.t, r.result.qdot) for r in runs)
            print(f"| {preset} | {spec.name} | {rms:.2f} | {rot:.1f} | {count} |", flush=True)


if __name__ == "__main__":
    main()

"""Clean data: does ``ours`` lose to the paper's RJM when the samples carry no noise?

Usage: python -m benchmarks.experiments.clean_data [--out runs/clean] [--presets ...]

A clean recording (a 240 Hz optical take, a good MVN export) has far less than the simulated
1 mm / 0.2° of noise; a filter tuned for that noise lags on it. Two clean condition sets, both
with the 30 ms latency and the arm's own speed limits: ``clean-poses`` (poses only, no velocity
channel: a mocap file) and ``clean-suit`` (poses and the suit's velocity channel, both
noise-free). Methods: ``rjm`` (the suit's velocity where there is one, else finite
differences), ``ours``, and ``ours`` with its noise fixed at the configured 1 mm / 0.2°
(``kf_adaptive = false``: what it did before the online noise estimate). Seed 0 (nothing is
random here). Writes ``clean.md``; prints it.
"""

from __future__ import annotations

import dataclasses

from benchmarks import common
from sracomp.compensation.methods import get_method
from sracomp.evaluation.experiments import run_many
from sracomp.evaluation.runs import write_report
from sracomp.motion.presets import PRESETS, make_trajectory
from sracomp.sim.conditions import Conditions

CLEAN = (
    Conditions("clean-poses", 0.0, 60.0, 0.03, 0.0, 0.0, suit_velocity=False),
    Conditions("clean-suit", 0.0, 60.0, 0.03, 0.0, 0.0, noise_vel=0.0, noise_angvel_deg=0.0),
)


def main() -> None:
    parser = common.parser(__doc__, out="runs/clean", jobs=True)
    parser.add_argument("--presets", default=",".join(PRESETS))
    args = parser.parse_args()
    presets = args.presets.split(",")
    ours = get_method("ours")
    fixed = dataclasses.replace(ours, name="ours (fixed noise)",
                                overrides=(*ours.overrides, ("kf_adaptive", False)))  # fmt: skip
    methods = (get_method("rjm"), ours, fixed)
    setup = common.default_setup()
    parts = [
        "# Clean data: ours against the paper's RJM",
        "",
        "RMS EE position error (mm) from the homing target; 30 ms latency, datasheet speed "
        "limits, no noise (`python -m benchmarks.experiments.clean_data`).",
        "",
    ]
    trajs = {p: make_trajectory(p) for p in presets}
    items = [(setup, m, trajs[p], cond, 0) for cond in CLEAN for m in methods for p in presets]
    records = iter(run_many(items, max(1, args.jobs)))
    wins = 0
    for cond in CLEAN:
        parts += [f"## {cond.name}", "", "| method | " + " | ".join(presets) + " |",
                  "|---|" + "---|" * len(presets)]  # fmt: skip
        rms = {}
        for m in methods:
            rms[m.name] = [next(records).run.rms_pos for _ in presets]  # the items' order
            parts.append(f"| {m.name} | " + " | ".join(f"{1000 * v:.2f}" for v in rms[m.name])
                         + " |")  # fmt: skip
        wins += sum(o <= r for o, r in zip(rms["ours"], rms["rjm"], strict=True))
        parts.append("")
    parts.append(f"ours ≤ rjm on {wins} of {len(presets) * len(CLEAN)} clean cells.")
    print(write_report(args.out, "clean.md", parts), end="")


if __name__ == "__main__":
    main()

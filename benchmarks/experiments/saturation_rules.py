"""What the position level should aim at when the joints cannot follow: rules compared.

Usage: python -m benchmarks.experiments.saturation_rules [--seeds 3] [--presets all]
       [--out runs/saturation]

Under the paper's 0.1 rad/s limit the arm is saturated much of the time on fb, random3d,
lean and random6d: the EE velocity the position level asks for, b_v = −v_B + K_P Δp_E, lies
outside what the joint box allows, and the strict least squares takes the allowed velocity
nearest to it. Which target is best then is a question about the future the myopic step does
not see. This runs the strict hierarchical QP (``hqp``, the same order and bounds as ``ours``)
with the position target shaped three ways, beside ``ours`` (whose kernel softens K_P to
``k_p_saturated`` = 2 /s at the steps where −v_B is out of reach) and Pink (soft priority, its
default weights), on every preset under paper conditions:

* ``strict``: b_v as is (``hqp`` unchanged);
* ``ff_first``: where the feed-forward −v_B alone is outside the box (the base's motion itself
  cannot be cancelled), the feedback is dropped for that step: cancel what the motion allows,
  correct the accumulated error once the joints have room;
* ``fb_clamp``: the feedback term K_P Δp_E limited to 0.01 m/s (an anti-windup of the
  position feedback; 0.03 m/s changes little).

Prints and writes ``saturation.md``: RMS EE position error (mm) and RMS orientation error (°)
over the seeds, mean ± 95 % interval.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from benchmarks import common
from sracomp.compensation import controller as controller_module
from sracomp.compensation.hqp import HQP
from sracomp.evaluation.experiments import run_preset
from sracomp.evaluation.runs import write_report
from sracomp.evaluation.stats import mean_interval
from sracomp.motion.presets import PRESETS
from sracomp.sim.conditions import get_conditions

FEEDBACK_CLAMP = 0.01  # m/s


class FeedForwardFirst(HQP):
    """``hqp`` whose position feedback is dropped at the steps where −v_B is infeasible."""

    def solve(self, task: np.record) -> np.ndarray:
        jv, n = task.jac[:3], task.jac.shape[1]
        x = self._solve(0, jv.T @ jv + self.regularization * np.eye(n), jv.T @ task.v_b,
                        np.zeros((0, n)), np.zeros(0), task.lower, task.upper)  # fmt: skip
        if x is not None and np.linalg.norm(jv @ x + task.v_b) > 1e-6:
            task.dp_e[:] = 0.0
        return super().solve(task)


class FeedbackClamp(HQP):
    """``hqp`` with ‖K_P Δp_E‖ limited to :data:`FEEDBACK_CLAMP`."""

    def solve(self, task: np.record) -> np.ndarray:
        norm = float(np.linalg.norm(self.k_p * task.dp_e))
        if norm > FEEDBACK_CLAMP:
            task.dp_e[:] *= FEEDBACK_CLAMP / norm
        return super().solve(task)


RULES: dict[str, tuple[str, type[HQP] | None]] = {
    "ours": ("ours", None),
    "strict": ("hqp", None),
    "ff_first": ("hqp", FeedForwardFirst),
    "fb_clamp": ("hqp", FeedbackClamp),
    "pink": ("pink", None),
}


#: The controller module's own solver factory (each rule wraps this one, never another rule's).
MAKE_SOLVER = controller_module.make_solver


def with_solver(cls: type[HQP] | None) -> Callable[..., object | None]:
    """A ``make_solver`` that builds ``cls`` where the config asks for ``hqp``."""

    def make(config, arm, limits):  # type: ignore[no-untyped-def]
        if cls is not None and config.solver == "hqp":
            return cls(config.k_p, config.k_o, config.posture_gain)
        return MAKE_SOLVER(config, arm, limits)

    return make


def main() -> None:
    parser = common.parser(__doc__, out="runs/saturation", seeds=3, presets="all")
    args = parser.parse_args()
    presets = list(PRESETS) if args.presets == "all" else args.presets.split(",")
    setup = common.default_setup()
    paper = get_conditions("paper")
    parts = [
        "# Position targets under saturation, paper conditions (0.1 rad/s)",
        "",
        f"`python -m benchmarks.experiments.saturation_rules` (seeds 0–{args.seeds - 1}, "
        "mean ± 95 % "
        "interval): RMS EE position error (mm) / RMS orientation error (°).",
        "",
        "| preset | " + " | ".join(RULES) + " |",
        "|---" * (len(RULES) + 1) + "|",
    ]
    start = time.perf_counter()
    try:
        for preset in presets:
            cells = []
            for method, cls in RULES.values():
                controller_module.make_solver = with_solver(cls)
                pos, rot = [], []
                for seed in range(args.seeds):
                    run = run_preset(setup, method, preset, paper, seed=seed).run
                    pos.append(1000.0 * run.rms_pos)
                    rot.append(run.rms_rot_deg)
                (mp, ip), (mr, _) = mean_interval(pos), mean_interval(rot)
                cells.append(f"{mp:.2f} ± {ip:.2f} / {mr:.1f}")
            parts.append(f"| {preset} | " + " | ".join(cells) + " |")
            print(parts[-1], flush=True)
    finally:
        controller_module.make_solver = MAKE_SOLVER
    parts += ["", f"{time.perf_counter() - start:.0f} s."]
    print(write_report(args.out, "saturation.md", parts), end="")


if __name__ == "__main__":
    main()

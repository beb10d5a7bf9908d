"""Command smoothing with its lag predicted away: a negative result, kept to be re-run.

Usage: python -m benchmarks.experiments.smoothing_lead [--presets random3d,ud] [--seeds 2]
       [--taus 0,0.0333,0.05,0.08]

Issue 36: ``command_smoothing`` τ (a first-order lag of the command) removes the sensor noise
from the joint commands but delays the compensation, so the EE error grows with τ. The classic
remedy is a lead: predict the torso τ further ahead (``ours`` predicts past the sensor latency;
here its ``latency`` option is the conditions' latency + τ), so that the lagged command lands on
time. Per preset (``datasheet`` conditions), ``ours`` at each τ without and with the lead:
EE position RMS (mm, mean over the seeds, and against τ = 0), the command's acceleration RMS and
sign changes per second against ``oracle_rts`` (the floor) — the ratios of issue 36's target
(EE ≤ 1.1×, acceleration and sign changes ≤ 2×).
"""

from __future__ import annotations

import numpy as np

from benchmarks import common
from sracomp.compensation.methods import MethodSpec, get_method
from sracomp.evaluation.experiments import run_experiment
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions


def spec(tau: float, lead: bool, latency: float) -> MethodSpec:
    """``ours`` with smoothing τ (s) and, with ``lead``, the prediction τ further ahead."""
    ours = get_method("ours")
    overrides = (*ours.overrides, ("command_smoothing", tau))
    if lead:
        overrides = (*overrides, ("latency", latency + tau))
    return MethodSpec(f"ours τ={tau:g}{' lead' if lead else ''}", ours.description, overrides)


def main() -> None:
    parser = common.parser(__doc__, presets="random3d,ud", seeds=2)
    parser.add_argument("--taus", default="0,0.0333,0.05,0.08", help="smoothing τ values (s)")
    args = parser.parse_args()
    cond = get_conditions("datasheet")
    setup = common.default_setup()
    print("| preset | τ ms | lead | EE mm | EE / τ=0 | accel rad/s² | / floor | flips /s "
          "| / floor |")
    print("|---|---|---|---|---|---|---|---|---|")
    def means(method: object, preset: str) -> tuple[float, float, float]:
        """EE RMS (mm), acceleration RMS and sign changes, each the seeds' mean."""
        runs = [run_experiment(setup, method, make_trajectory(preset), cond, seed=s).run
                for s in range(args.seeds)]  # fmt: skip
        return (1000 * float(np.mean([r.rms_pos for r in runs])),
                float(np.mean([r.rms_command_accel for r in runs])),
                float(np.mean([r.sign_reversals_per_s for r in runs])))  # fmt: skip

    for preset in args.presets.split(","):
        _, floor_a, floor_f = means("oracle_rts", preset)
        base = None
        for tau in (float(x) for x in args.taus.split(",")):
            for lead in (False, True) if tau > 0 else (False,):
                ee, acc, flips = means(spec(tau, lead, cond.latency), preset)
                base = ee if base is None else base
                print(f"| {preset} | {1000 * tau:.1f} | {'yes' if lead else 'no'} | {ee:.2f} | "
                      f"{ee / base:.2f} | {acc:.2f} | {acc / floor_a:.1f} | {flips:.1f} | "
                      f"{flips / floor_f:.1f} |", flush=True)


if __name__ == "__main__":
    main()

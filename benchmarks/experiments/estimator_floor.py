"""How close can a causal estimate of these samples get? The torso estimator alone, and where
the controller's millimetre goes.

Usage: python -m benchmarks.experiments.estimator_floor [--out runs/estimator] [--seeds 2]
       [--presets ud,fb,random3d] [--conditions datasheet]

1. *The estimator alone*: the IMM of ``ours`` (fusing the suit's velocity channel, noise
   estimated online) run over the noisy samples of each preset, predicting the torso position
   ``latency`` seconds past each sample as ``ours`` does; the 3-D RMS of that prediction
   against the true position at that instant (mm, after the 0.5 s homing window, mean over
   the seeds), for a grid of white-jerk process noise (m²/s⁵) × velocity-channel weight (m/s).
   Each preset's best cell says how far tuning this estimator can go.
2. *Where the controller's error goes* (``ours``, first preset, seed 0): at every control
   instant the RMS of the true EE error (from the homing target), of the error the controller
   believes (−Δp_E, from its torso estimate) and of their difference (the estimate's error
   carried to the EE); the rest of the true error is the zero-order hold — a command acts
   until the next arrival.

Writes ``estimator.md``; prints it.
"""

from __future__ import annotations

import itertools

import numpy as np

from benchmarks import common
from sracomp.app.setup import Setup
from sracomp.compensation.estimation import Estimator, KalmanTuning, TorsoState
from sracomp.compensation.methods import get_method
from sracomp.evaluation.experiments import run_experiment
from sracomp.evaluation.runs import write_report
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import Conditions, get_conditions

PROCESS = (0.001, 0.003, 0.01, 0.03, 0.1)
VELOCITY_WEIGHT = (0.005, 0.01, 0.02)
HOME_WINDOW = 0.5


def prediction_rms(preset: str, tuning: KalmanTuning, cond: Conditions, seeds: int) -> float:
    """3-D RMS (m) of the IMM's torso position predicted ``cond.latency`` past each sample."""
    traj = make_trajectory(preset)
    out = TorsoState()
    per_seed = []
    for seed in range(seeds):
        samples, _ = cond.sensor(seed=seed).observe(traj)
        est = Estimator("imm", tuning)
        est.reset(samples[0])
        err = []
        for sample in samples[1:]:
            est.update(sample)
            est.predict(cond.latency, out)
            if sample.t - traj.t[0] >= HOME_WINDOW:
                err.append(out.p - traj.sample(sample.t + cond.latency).p)
        per_seed.append(float(np.sqrt(np.mean(np.sum(np.square(err), axis=1)))))
    return float(np.mean(per_seed))


def error_budget(setup: Setup, preset: str, cond: Conditions) -> tuple[float, float, float]:
    """``ours`` on ``preset``, seed 0: RMS (m) at the control instants after the paper's initial
    window of the true EE error, of the believed one (−Δp_E) and of their difference."""
    rec = run_experiment(setup, "ours", make_trajectory(preset), cond, seed=0)
    res = rec.result
    rows = np.searchsorted(res.t, res.control_t)
    keep = rows < len(res.t)
    rows = rows[keep]
    true_err = (res.ee_p - res.home_ee_p)[rows]
    believed = -res.dp_e[keep]
    after = res.t[rows] >= rec.result.meta["evaluation_from_s"]

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum(x[after] ** 2, axis=1))))

    return rms(true_err), rms(believed), rms(true_err - believed)


def main() -> None:
    parser = common.parser(
        __doc__, out="runs/estimator", seeds=2, presets="ud,fb,random3d", conditions="datasheet"
    )
    args = parser.parse_args()
    presets = args.presets.split(",")
    cond = get_conditions(args.conditions)
    ours = get_method("ours")
    default = dict(ours.overrides)
    assert default["kf_fuse_velocity"] and default["kf_adaptive"]  # what ours runs
    parts = [
        f"# The estimator alone, {cond.name} conditions",
        "",
        f"`python -m benchmarks.experiments.estimator_floor` (seeds 0–{args.seeds - 1}): "
        "3-D RMS (mm) of the "
        f"IMM's torso position predicted {1000 * cond.latency:.0f} ms past each sample; the "
        "default tuning is process 0.1, velocity weight 0.01.",
        "",
        "| process m²/s⁵ | velocity m/s | " + " | ".join(presets) + " |",
        "|---|---|" + "---|" * len(presets),
    ]
    best = {p: (np.inf, None) for p in presets}
    for q, mv in itertools.product(PROCESS, VELOCITY_WEIGHT):
        tuning = KalmanTuning(process_pos=q, meas_vel=mv, fuse_velocity=True, adaptive=True)
        cells = []
        for p in presets:
            r = 1000.0 * prediction_rms(p, tuning, cond, args.seeds)
            cells.append(r)
            if r < best[p][0]:
                best[p] = (r, (q, mv))
        parts.append(f"| {q:g} | {mv:g} | " + " | ".join(f"{c:.3f}" for c in cells) + " |")
        print(parts[-1], flush=True)
    parts += ["", "Best cell per preset: " + "; ".join(
        f"{p} {r:.3f} mm (process {qm[0]:g}, velocity {qm[1]:g})" for p, (r, qm) in best.items()
    ) + ".", ""]  # fmt: skip
    setup = common.default_setup()
    true_rms, believed, estimate = error_budget(setup, presets[0], cond)
    parts += [
        f"## Where the error of ours goes ({presets[0]}, seed 0)",
        "",
        "| at the control instants | RMS mm |",
        "|---|---|",
        f"| true EE error (from the homing target) | {1000 * true_rms:.3f} |",
        f"| the error the controller believes (−Δp_E) | {1000 * believed:.3f} |",
        f"| their difference: the torso estimate's error at the EE | {1000 * estimate:.3f} |",
    ]
    print(write_report(args.out, "estimator.md", parts), end="")


if __name__ == "__main__":
    main()

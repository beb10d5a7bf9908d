"""Mount calibration with a known mount error: recovery, run time, and the EE error it saves.

Usage: python -m benchmarks.experiments.calibration [--seeds 5] [--duration 60] [--json]

The true mount is the right-shoulder preset moved by 1 cm along and 3° about each Σ_H axis
(``sracomp.evaluation.calibration_sessions``: the wearer moves in six DoF for ``--duration`` s;
fixed point: the arm holds its EE on a point; tracker: the arm moves its joints, a tracker
sees the EE with 0.5 mm noise; suit noise 1 mm, 0.2°). Per seed: both procedures' errors
(mm, °) and run time; then ``ours`` (datasheet conditions) on random6d and sway configured
with the nominal mount (the error uncorrected) and with the calibrated one.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time

import numpy as np
from scipy.spatial.transform import Rotation

from benchmarks import common
from sracomp.app.setup import Setup
from sracomp.evaluation.calibration_sessions import simulate_session
from sracomp.evaluation.experiments import run_experiment
from sracomp.evaluation.stats import mean_interval
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.mount_fit import calibrate_mount
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions
from sracomp.spatial import rotation_angle_between

ERROR = (0.01, 0.01, 0.01, 3.0, 3.0, 3.0)  # m and degrees


def remaining_error(true: Mount, configured: Mount) -> tuple[float, ...]:
    """``mount_error`` (m, deg) that makes the simulator's mount ``true`` when the controller
    is configured with ``configured`` (see Mount.perturbed)."""
    dp = true.p_hb - configured.p_hb
    rv = Rotation.from_matrix(true.r_hb @ configured.r_hb.T).as_rotvec(degrees=True)
    return tuple(float(x) for x in (*dp, *rv))


def main() -> None:
    parser = common.parser(__doc__, seeds=5)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    arm = ArmModel.builtin("gen3lite")
    nominal = Mount.preset("right")
    setup = Setup.create(arm, nominal)
    err = np.array(ERROR[:3] + tuple(math.radians(x) for x in ERROR[3:]))
    true = nominal.perturbed(err)
    cond = get_conditions("datasheet")
    rows = []
    for seed in range(args.seeds):
        for procedure in ("fixed-point", "tracker"):
            tracker = procedure == "tracker"
            s = simulate_session(arm, true, setup.q0, duration=args.duration, hold=not tracker,
                                 tracker_noise=0.0005 if tracker else None, seed=seed)  # fmt: skip
            t0 = time.perf_counter()
            ee_b = np.array([arm.fk(q)[0] for q in s.q])
            fit = calibrate_mount(s.t, s.p_h, s.q_h, ee_b, nominal, s.tracked)
            took = time.perf_counter() - t0
            row = {
                "seed": seed,
                "procedure": procedure,
                "position_error_mm": 1000 * float(np.linalg.norm(fit.mount.p_hb - true.p_hb)),
                "angle_error_deg": math.degrees(rotation_angle_between(fit.mount.r_hb, true.r_hb)),
                "std_mm": (1000 * fit.std[:3]).tolist(),
                "std_deg": np.degrees(fit.std[3:]).tolist(),
                "poorly_observed": fit.poorly_observed,
                "seconds": took,
            }
            calibrated = Setup(arm, fit.mount, setup.q0, setup.controller, setup.pinned)
            for preset in ("random6d", "sway"):
                traj = make_trajectory(preset)
                wrong = dataclasses.replace(cond, mount_error=ERROR)
                fixed = dataclasses.replace(cond, mount_error=remaining_error(true, fit.mount))
                before = run_experiment(setup, "ours", traj, wrong, seed=seed).run.rms_pos
                after = run_experiment(calibrated, "ours", traj, fixed, seed=seed).run.rms_pos
                right = run_experiment(
                    Setup(arm, true, setup.q0, setup.controller, setup.pinned), "ours", traj,
                    cond, seed=seed,
                ).run.rms_pos  # fmt: skip
                row[preset] = {"wrong_mm": 1000 * before, "calibrated_mm": 1000 * after,
                               "true_mount_mm": 1000 * right}  # fmt: skip
            rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"true mount error {ERROR[:3]} m, {ERROR[3:]}°; {args.duration:g} s sessions, "
          f"{args.seeds} seeds (mean ± 95 % interval; max)")  # fmt: skip
    for procedure in ("fixed-point", "tracker"):
        rs = [r for r in rows if r["procedure"] == procedure]

        def cell(values: list[float], fmt: str = ".2f") -> str:
            m, h = mean_interval(values)
            return f"{m:{fmt}} ± {h:{fmt}} (max {max(values):{fmt}})"

        print(
            f"\n{procedure}: position {cell([r['position_error_mm'] for r in rs])} mm, "
            f"angle {cell([r['angle_error_deg'] for r in rs], '.3f')}°, run time "
            f"{cell([r['seconds'] for r in rs])} s; "
            f"poorly observed: {sorted({p for r in rs for p in r['poorly_observed']}) or 'none'}"
        )
        for preset in ("random6d", "sway"):
            print(f"  ours on {preset} (datasheet): wrong mount "
                  f"{cell([r[preset]['wrong_mm'] for r in rs])} mm → calibrated "
                  f"{cell([r[preset]['calibrated_mm'] for r in rs])} mm (true mount "
                  f"{cell([r[preset]['true_mount_mm'] for r in rs])} mm)")  # fmt: skip


if __name__ == "__main__":
    main()

"""Working postures of three arms on both shoulders: search time, conditioning, and the RMS EE
error they give, the previous choice (nominal cost at q0) beside the new one (worst case over
the torso excursion), under datasheet and paper conditions.

Usage: python -m benchmarks.experiments.postures [--seeds 3] [--presets random3d,fb] [--json]

Arms: the built-in Gen3 lite and Panda, and a UR3 written here from Universal Robots' published
DH parameters (``sracomp.kinematics.dh.UR3_DH``). For an arm whose default-target posture is
poorly conditioned the nearby target ``sracomp posture`` suggests is run too. RMS EE position
error (mm) after the initial 3 s window, mean ± 95 % interval (Student t) over the seeds;
``ours`` and ``rjm``.
"""

from __future__ import annotations

import json
import math
import statistics
import tempfile
import time
from pathlib import Path

from scipy import stats

from benchmarks import common
from sracomp.app.setup import Setup
from sracomp.evaluation.experiments import run_preset
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.dh import UR3_DH, urdf_from_dh
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.posture import find_posture, suggest_target
from sracomp.sim.conditions import CONDITIONS


def interval(values: list[float]) -> tuple[float, float]:
    mean = statistics.fmean(values)
    if len(values) < 2:
        return mean, math.nan
    half = stats.t.ppf(0.975, len(values) - 1) * statistics.stdev(values) / math.sqrt(len(values))
    return mean, half


def main() -> None:
    parser = common.parser(__doc__, seeds=3, presets="random3d,fb", methods="rjm,ours")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp())
    (folder / "ur3.urdf").write_text(urdf_from_dh("ur3", UR3_DH))
    arms = {
        "gen3lite": ArmModel.builtin("gen3lite"),
        "panda": ArmModel.builtin("panda"),
        "ur3 (DH)": ArmModel(folder / "ur3.urdf", name="ur3"),
    }
    presets = args.presets.split(",")
    methods = args.methods.split(",")
    rows = []
    for arm_name, arm in arms.items():
        for side in ("right", "left"):
            mount = Mount.preset(side)
            candidates = []
            for label, criterion in (("previous (nominal)", "nominal"), ("chosen", "worst_case")):
                start = time.perf_counter()
                rep = find_posture(arm, mount, criterion=criterion)
                candidates.append((label, rep, time.perf_counter() - start))
            if candidates[-1][1].poorly_conditioned:
                start = time.perf_counter()
                found = suggest_target(arm, mount)
                if found is not None:
                    target, rep = found
                    label = f"chosen, --target {','.join(f'{v:g}' for v in target)}"
                    candidates.append((label, rep, time.perf_counter() - start))
            for label, rep, search_s in candidates:
                setup = Setup.create(arm, mount, rep.q)
                for cond in ("datasheet", "paper"):
                    for method in methods:
                        errs = {
                            preset: [
                                1000 * run_preset(setup, method, preset, CONDITIONS[cond],
                                                  seed=seed).run.rms_pos
                                for seed in range(args.seeds)
                            ]
                            for preset in presets
                        }  # fmt: skip
                        rows.append(
                            {
                                "arm": arm_name, "mount": side, "posture": label,
                                "search_s": search_s, "sigma": rep.sigma_position,
                                "worst_sigma": rep.worst_sigma_position,
                                "warning": rep.poorly_conditioned, "conditions": cond,
                                "method": method,
                                "rms_mm": {p: interval(v) for p, v in errs.items()},
                            }
                        )  # fmt: skip
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    head = " | ".join(f"{p} RMS mm" for p in presets)
    print(
        "| arm | mount | posture | search s | σ(J_Mv) at q0 / worst (m/rad) | conditions | "
        f"method | {head} |"
    )
    print("|" + "---|" * (8 + len(presets)))
    for r in rows:
        cells = " | ".join(f"{m:.2f} ± {h:.2f}" for m, h in r["rms_mm"].values())
        warn = " ⚠" if r["warning"] else ""
        print(
            f"| {r['arm']} | {r['mount']} | {r['posture']} | {r['search_s']:.2f} | "
            f"{r['sigma']:.3f} / {r['worst_sigma']:.3f}{warn} | {r['conditions']} | "
            f"{r['method']} | {cells} |"
        )
    print(f"\n{args.seeds} seeds; ⚠: poorly conditioned (worst σ below 0.08 m/rad)")


if __name__ == "__main__":
    main()

"""Ablation: what each ingredient of ``ours`` adds, from the paper's RJM up.

Usage: python -m benchmarks.experiments.ablation [--out runs/ablation] [--seeds 10] [--presets ...]
                                     [--conditions paper,datasheet,suit]

Each step adds one ingredient to the one before (the controller options in brackets):

1. ``rjm(fd)`` — the paper's RJM, torso velocity by finite differences of the poses
   [solver rjm, estimator fd, acceleration_limits off — the paper's commands];
2. ``rjm(suit v)`` — the suit's own velocity channel, as the paper's system had [estimator suit];
3. ``+ IMM`` — the IMM estimator fusing that velocity, its noise estimated online
   [estimator imm, kf_fuse_velocity, kf_adaptive];
4. ``+ prediction`` — past the sensor latency and over the held period [predict, latency];
5. ``+ rotation`` — torso-rotation compensation, the full floating-base model [rotation];
6. ``+ limit-aware`` — the bounded two-level least squares instead of RJM + clamp
   [solver bounded];
7. ``+ home, K_P`` — home refinement and K_P = 10 /s;
8. ``+ accel limits`` — the arm's joint acceleration limits on [acceleration_limits]
   (every method's default);
9. ``+ saturation K_P`` — K_P = 2 /s at the steps where the torso moves faster than the
   joints can follow [k_p_saturated];
10. ``+ saturation hold`` — ... and for 0.1 s after such a step [k_p_saturated_hold]: this
   step is ``ours`` as shipped.

Default arm (Gen3 lite, right shoulder), the translation presets ud, fb, random3d and the
rotation presets lean, twist, random6d, N sensor seeds; each cell is the mean RMS EE position
error (mm) ± the 95 % Student-t interval over the seeds, with the mean RMS orientation error
(°) beside it. Writes ``ablation.md`` and ``ablation.json``; prints the tables.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from benchmarks import common
from sracomp.cli.runs import batch_progress
from sracomp.compensation.methods import MethodSpec, get_method
from sracomp.evaluation.experiments import run_many
from sracomp.evaluation.stats import mean_interval
from sracomp.io.atomic import write_json, write_text
from sracomp.motion.presets import PRESETS, make_trajectory
from sracomp.sim.conditions import get_conditions

STEPS: tuple[tuple[str, tuple[tuple[str, object], ...]], ...] = (
    ("rjm(fd)", (("solver", "rjm"), ("estimator", "fd"), ("acceleration_limits", False))),
    ("rjm(suit v)", (("estimator", "suit"),)),
    ("+ IMM", (("estimator", "imm"), ("kf_fuse_velocity", True), ("kf_adaptive", True))),
    ("+ prediction", (("predict", True),)),
    ("+ rotation", (("rotation", True),)),
    ("+ limit-aware", (("solver", "bounded"),)),
    ("+ home, K_P", (("home_refine", True), ("k_p", 10.0))),
    ("+ accel limits", (("acceleration_limits", True),)),
    ("+ saturation K_P", (("k_p_saturated", 2.0),)),
    ("+ saturation hold", (("k_p_saturated_hold", 0.1),)),
)


def ablation_specs() -> list[MethodSpec]:
    """One method per step, each with the overrides of every step up to it."""
    specs, acc = [], {}
    for name, overrides in STEPS:
        acc.update(overrides)
        specs.append(MethodSpec(name, name, tuple(acc.items())))
    return specs


def main() -> None:
    parser = common.parser(
        __doc__, out="runs/ablation", seeds=10, presets="ud,fb,random3d,lean,twist,random6d",
        conditions="paper,datasheet,suit", jobs=True,
    )
    args = parser.parse_args()
    presets = args.presets.split(",")
    for p in presets:
        if p not in PRESETS:
            parser.error(f"unknown preset {p!r} (known: {', '.join(PRESETS)})")
    conds = [get_conditions(c) for c in args.conditions.split(",")]
    specs = ablation_specs()
    ours = dict(get_method("ours").overrides)
    last = dict(specs[-1].overrides)
    assert all(last[k] == v for k, v in ours.items()), "the chain must end at ours"
    setup = common.default_setup()
    motions = {p: make_trajectory(p) for p in presets}
    total = len(conds) * len(presets) * len(specs) * args.seeds
    results: dict[tuple[str, str, str], list[tuple[float, float]]] = {}
    start = time.perf_counter()
    items = [(setup, spec, traj, c, seed) for c in conds for traj in motions.values()
             for spec in specs for seed in range(args.seeds)]  # fmt: skip
    with batch_progress() as bar:
        task = bar.add_task("ablation", total=total)
        records = run_many(items, max(1, args.jobs), lambda _i: bar.update(task, advance=1))
    for (_, spec, traj, c, _), rec in zip(items, records, strict=True):
        results.setdefault((c.name, traj.name, spec.name), []).append(
            (rec.run.rms_pos, rec.run.rms_rot_deg)
        )
    elapsed = time.perf_counter() - start
    parts = [
        "# Ablation: from the paper's RJM to ours",
        "",
        f"Gen3 lite, right shoulder; {args.seeds} seeds per cell; {total} runs in {elapsed:.0f} s "
        "(`python -m benchmarks.experiments.ablation`). Each row adds one ingredient to the row "
        "above "
        "(see the script's docstring); RMS EE position error in mm, mean ± 95 % interval over "
        "the seeds, then the mean RMS orientation error in degrees.",
        "",
    ]
    for c in conds:
        parts += [f"## {c.name} conditions", "", "| step | " + " | ".join(presets) + " |",
                  "|---|" + "---|" * len(presets)]  # fmt: skip
        for spec in specs:
            cells = []
            for p in presets:
                vals = np.array(results[c.name, p, spec.name])
                m, h = mean_interval(1000.0 * vals[:, 0])
                cells.append(f"{m:.2f} ± {h:.2f} ({vals[:, 1].mean():.1f}°)")
            parts.append(f"| {spec.name} | " + " | ".join(cells) + " |")
        parts.append("")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "ablation.md", "\n".join(parts))
    write_json(
        out / "ablation.json",
        {
            "seeds": args.seeds,
            "steps": [{"name": s.name, "overrides": dict(s.overrides)} for s in specs],
            "rows": [
                {
                    "conditions": c,
                    "preset": p,
                    "step": s,
                    "rms_pos_m": [v[0] for v in vals],
                    "rms_rot_deg": [v[1] for v in vals],
                }
                for (c, p, s), vals in results.items()
            ],
        },
    )
    print("\n".join(parts))
    print(f"wrote {out / 'ablation.md'}, ablation.json")


if __name__ == "__main__":
    main()

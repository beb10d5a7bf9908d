"""Every method × every preset × conditions paper, datasheet and suit, from the simulated truth.

Usage: python -m benchmarks.experiments.compensation [--out runs/benchmark] [--methods ...]
    [--presets ...]
                                         [--seed S] [--seeds N]

Writes ``compensation.md`` (the full table — RMS and max EE position error in mm, RMS orientation
error in degrees, the paper's e on the main axis and D_E, the ratio to ``oracle``, limit
violations — a preset × method RMS matrix per condition set, and the targets of the
"beyond the paper" issue checked against the numbers), ``compensation.json`` and
``compensation.png``. The RMS matrices are over ``--seeds`` sensor-noise seeds (default 10,
starting at ``--seed``) as mean ± the 95 % Student-t interval of the mean; the targets, the
smoothness table and the full table are those of the first seed. ``sracomp compare --presets
all --methods all --conditions paper,datasheet`` runs the same set for one seed.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from benchmarks import common
from sracomp.cli.runs import batch_progress
from sracomp.compensation.methods import METHOD_SPECS
from sracomp.evaluation.compare import (
    CompareRow,
    rows_to_markdown,
    rows_to_matrix,
    run_compare_seeds,
)
from sracomp.evaluation.figures import compare_figure
from sracomp.io.atomic import write_json, write_text
from sracomp.motion.presets import PRESETS
from sracomp.sim.conditions import get_conditions

TRANSLATION = ("ud", "lr", "fb", "random3d")
ROTATION = ("lean", "twist", "random6d")
OURS = ("ours_nopred", "ours", "hqp", "pink")


def causal(method: str) -> bool:
    """True for a method a live controller could run (not none, not an oracle)."""
    return method != "none" and not METHOD_SPECS[method].oracle


def best(rows: Sequence[CompareRow], cond: str, preset: str) -> CompareRow | None:
    """The lowest-RMS causal method (not an oracle, not none) on one preset, if it was run."""
    cands = [r for r in rows if (r.conditions, r.preset) == (cond, preset) and causal(r.method)]
    return min(cands, key=lambda r: r.rms_pos, default=None)


def find(rows: Sequence[CompareRow], cond: str, preset: str, method: str) -> CompareRow | None:
    return next(
        (r for r in rows if (r.conditions, r.preset, r.method) == (cond, preset, method)), None
    )


def seed_means(rows: Sequence[CompareRow]) -> dict[tuple[str, str, str], float]:
    """Mean RMS EE position error (m) over the seeds per (conditions, preset, method)."""
    acc: dict[tuple[str, str, str], list[float]] = {}
    for r in rows:
        acc.setdefault((r.conditions, r.preset, r.method), []).append(r.rms_pos)
    return {k: sum(v) / len(v) for k, v in acc.items()}


def noisy_floor_targets(all_rows: Sequence[CompareRow]) -> str:
    """The trustworthy-numbers issue's targets on the seed means: ours ≤ 0.8 mm on the
    translation presets under datasheet and suit conditions; ours ≤ 1.1 × the noisy-input
    floor (``oracle_rts``) everywhere."""
    mean = seed_means(all_rows)
    out = [
        "## Targets on the seed means (ours)",
        "",
        "| target | conditions | preset | measured | verdict |",
        "|---|---|---|---|---|",
    ]
    for (cond, preset, method), value in mean.items():
        if method != "ours":
            continue
        if cond in ("datasheet", "suit") and preset in TRANSLATION:
            ok = value <= 0.0008
            out.append(f"| ours ≤ 0.8 mm | {cond} | {preset} | {1000 * value:.2f} mm | "
                       f"{'met' if ok else 'missed'} |")  # fmt: skip
        floor = mean.get((cond, preset, "oracle_rts"))
        if floor:
            ratio = value / floor
            out.append(f"| ours ≤ 1.1 × oracle_rts | {cond} | {preset} | {ratio:.2f} × | "
                       f"{'met' if ratio <= 1.1 else 'missed'} |")  # fmt: skip
    return "\n".join(out) + "\n"


def targets(rows: Sequence[CompareRow]) -> str:
    """The issue's targets, each checked against the measured rows."""
    out = [
        "## Targets",
        "",
        "| target | preset | best method | measured | verdict |",
        "|---|---|---|---|---|",
    ]

    def line(target: str, preset: str, b: CompareRow, measured: str, ok: bool) -> None:
        out.append(
            f"| {target} | {preset} | {b.method} | {measured} | {'met' if ok else 'missed'} |"
        )

    for p in TRANSLATION:
        b = best(rows, "datasheet", p)
        if b is None:
            continue
        line("datasheet: RMS ≤ 2 mm", p, b, f"{1000 * b.rms_pos:.2f} mm", b.rms_pos <= 0.002)
        line(
            "datasheet: ≤ 1.2 × oracle",
            p,
            b,
            f"{b.oracle_ratio:.1f} × oracle",
            b.oracle_ratio <= 1.2,
        )
        rjm = find(rows, "datasheet", p, "rjm")
        if rjm is not None:
            gain = rjm.rms_pos / b.rms_pos
            line("datasheet: ≥ 2 × lower than rjm", p, b, f"{gain:.2f} × lower", gain >= 2.0)
    for p in dict.fromkeys(r.preset for r in rows if r.conditions == "paper"):
        b = best(rows, "paper", p)
        if b is None:
            continue
        line("paper: ≤ 1.2 × oracle", p, b, f"{b.oracle_ratio:.2f} × oracle", b.oracle_ratio <= 1.2)
    for cond in ("datasheet", "paper"):
        for p in ROTATION:
            rjm = find(rows, cond, p, "rjm")
            if rjm is None or find(rows, cond, p, "none") is None:
                continue
            b = best(rows, cond, p)
            if b is None:
                continue
            gain = rjm.rms_pos / b.rms_pos
            line(f"{cond}: rotation ≥ 5 × lower than rjm", p, b, f"{gain:.1f} × lower", gain >= 5)
    viol = sum(r.violations for r in rows)
    for cond in ("paper", "datasheet"):  # the one-control-core issue: ours ≤ 1.1 × the best
        for p in dict.fromkeys(r.preset for r in rows if r.conditions == cond):
            ours = find(rows, cond, p, "ours")
            if ours is None:
                continue
            b = best([r for r in rows if r.method != "ours"], cond, p)
            if b is None:
                continue
            ratio = ours.rms_pos / b.rms_pos
            line(f"{cond}: ours ≤ 1.1 × best causal", p, b, f"{ratio:.2f} × {b.method}",
                 ratio <= 1.1)  # fmt: skip
    out.append(
        f"| zero limit violations in every run | all | all | {viol} | "
        f"{'met' if viol == 0 else 'missed'} |"
    )
    return "\n".join(out) + "\n"


def smoothness(rows: Sequence[CompareRow]) -> str:
    """Per condition set and method: RMS EE error beside how jumpy the command is."""
    out = [
        "## Error beside command smoothness",
        "",
        "Mean over the presets: RMS EE position error (mm), RMS orientation error (°), RMS change",
        "of the joint command per second (rad/s²) and joint-command sign reversals per second.",
        "",
        "| conditions | method | RMS mm | rot ° | RMS command accel rad/s² | reversals /s |",
        "|---|---|---|---|---|---|",
    ]
    for cond in dict.fromkeys(r.conditions for r in rows):
        for m in dict.fromkeys(r.method for r in rows):
            sel = [r for r in rows if (r.conditions, r.method) == (cond, m)]
            if not sel:
                continue
            pos, rot, acc, rev = (
                sum(getattr(r, f) for r in sel) / len(sel)
                for f in ("rms_pos", "rms_rot_deg", "rms_command_accel", "sign_reversals_per_s")
            )
            out.append(f"| {cond} | {m} | {1000 * pos:.2f} | {rot:.1f} | {acc:.2f} | {rev:.1f} |")
    return "\n".join(out) + "\n"


def main() -> None:
    parser = common.parser(
        __doc__, out="runs/benchmark", conditions="paper,datasheet,suit", jobs=True
    )
    parser.add_argument("--methods", default=",".join(METHOD_SPECS))
    parser.add_argument("--presets", default=",".join(PRESETS))
    parser.add_argument("--seed", type=int, default=0, help="first sensor-noise seed")
    parser.add_argument("--seeds", type=int, default=10, help="how many seeds (≥ 1)")
    args = parser.parse_args()
    seeds = list(range(args.seed, args.seed + args.seeds))
    methods = args.methods.split(",")
    presets = args.presets.split(",")
    conds = [get_conditions(c) for c in args.conditions.split(",")]
    setup = common.default_setup()
    total = len(methods) * len(presets) * len(conds) * len(seeds)
    start = time.perf_counter()
    with batch_progress() as bar:
        task = bar.add_task("benchmark", total=total)
        by_seed = run_compare_seeds(
            setup,
            presets,
            methods,
            conds,
            seeds,
            on_run=lambda seed, c, p, m: bar.update(
                task, advance=1, description=f"seed {seed} {c}/{p}/{m}"
            ),
            workers=max(1, args.jobs),
        )
    rows = by_seed[seeds[0]]
    all_rows = [r for seed in seeds for r in by_seed[seed]]
    elapsed = time.perf_counter() - start
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    parts = [
        "# Compensation benchmark",
        "",
        f"Default arm (gen3lite, right shoulder, q0 = {[round(float(x), 4) for x in setup.q0]}), "
        f"seeds {seeds[0]}–{seeds[-1]} ({len(seeds)}), {total} runs in {elapsed:.0f} s. "
        "Lengths in mm unless marked; RMS matrices give mean ± the 95 % interval of the mean "
        f"over the seeds; targets and the tables after them are seed {seeds[0]}; "
        "`× oracle` = RMS / RMS(oracle) under the same conditions.",
        "",
    ]
    for c in conds:
        parts += [
            f"## RMS EE position error (mm), {c.name} conditions",
            "",
            rows_to_matrix(all_rows, c.name),
        ]
    parts += [noisy_floor_targets(all_rows), targets(rows), smoothness(rows), "## Full table", "",
              rows_to_markdown(rows)]  # fmt: skip
    write_text(out / "compensation.md", "\n".join(parts))
    write_json(
        out / "compensation.json",
        {
            "seeds": seeds,
            "rows": [{"seed": seed, **asdict(r)} for seed in seeds for r in by_seed[seed]],
        },
    )
    compare_figure(rows, out / "compensation.png")
    print("\n".join(parts[:-3]))
    print(f"wrote {out / 'compensation.md'}, compensation.json, compensation.png")


if __name__ == "__main__":
    main()

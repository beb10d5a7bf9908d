"""The command-smoothing trade-off: EE error against command acceleration and sign changes.

Usage: python -m benchmarks.experiments.command_smoothing [--presets ud,lr,…] [--seeds 3]
       [--conditions datasheet,paper] [--taus 0,0.0167,0.0333,0.05] [--tuned]
       [--variant NAME=option:value,option:value …] [--figure smoothing.png] [--jobs N]

Issue 36: the default method's joint commands carry the sensor noise to the motors (joint
acceleration RMS 7.9× the RTS floor's on random3d under the datasheet's noise). For each
preset and condition set this runs ``ours`` with ``command_smoothing`` τ (s; 0 is today's
``ours``), ``oracle_rts`` (the same noisy samples smoothed over the whole take: the floor) and,
with ``--tuned``, ``ours`` with its estimator tuned for smooth output (``kf_adaptive`` off,
``kf_process_pos`` 0.01 m²/s⁵) at the same τ; with ``--variant``, ``ours`` with the given
controller options (τ = 0; e.g. ``nofuse=kf_fuse_velocity:false``: where the noise comes
from); then the three takes of ``../shared/fixtures/
real`` (their own samples, ``recorded`` conditions, homed as ``evaluate`` homes them).
Prints, per row, the EE position RMS (mm; mean ± 95 % interval over the seeds), the command's
acceleration RMS (rad/s²) and its sign changes per second (all joints) — the project's
``rms_command_accel`` and ``sign_reversals_per_s`` — with the ratios the issue's target reads:
EE against today's ``ours`` (≤ 1.1×), acceleration and sign changes against ``oracle_rts``
(≤ 2×); and a summary of each setting's worst ratios. ``--figure``: EE RMS against
acceleration RMS, one line per preset through the settings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchmarks import common
from sracomp.compensation.methods import MethodSpec, get_method
from sracomp.evaluation.experiments import RunRecord, run_many, run_take
from sracomp.evaluation.stats import mean_interval
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions

#: The issue's target: EE RMS within this of today's ``ours`` …
EE_RATIO = 1.1
#: … acceleration RMS and sign changes within this of ``oracle_rts``.
SMOOTH_RATIO = 2.0
#: The tuned estimator of ``--tuned`` (synthetic noise: smoother output, and on random3d a
#: lower EE error; the adaptive noise estimate is what lets clean real data pass unfiltered).
TUNED = (("kf_adaptive", False), ("kf_process_pos", 0.01))


@dataclass
class Row:
    """One setting on one take: means over the seeds (and the EE interval's half-width)."""

    ee_mm: float
    ee_half: float
    accel: float
    flips: float


def variant(text: str) -> MethodSpec:
    """``ours`` with the options of ``NAME=option:value,option:value`` (values as TOML reads
    them: true, false, numbers, else strings), named NAME."""
    import tomllib

    name, _, rest = text.partition("=")
    if not name or not rest:
        raise SystemExit(f"--variant {text!r}: expected NAME=option:value[,option:value…]")
    changes = []
    for item in rest.split(","):
        key, _, value = item.partition(":")
        changes.append((key, tomllib.loads(f"v = {value}")["v"] if value else value))
    ours = get_method("ours")
    return MethodSpec(name, ours.description, (*ours.overrides, *changes))


def settings(taus: list[float], tuned: bool, variants: list[str] = ()) -> list[MethodSpec]:
    """``ours`` at each τ (and the tuned estimator's), named by it; then the variants."""
    ours = get_method("ours")
    specs = [MethodSpec(f"ours τ={1000 * tau:.1f} ms", ours.description,
                        (*ours.overrides, ("command_smoothing", tau))) for tau in taus]  # fmt: skip
    if tuned:
        specs += [MethodSpec(f"tuned KF τ={1000 * tau:.1f} ms", ours.description,
                             (*ours.overrides, *TUNED, ("command_smoothing", tau)))
                  for tau in taus]  # fmt: skip
    return specs + [variant(v) for v in variants]


def row_of(records: list[RunRecord]) -> Row:
    ee, half = mean_interval([1000.0 * r.run.rms_pos for r in records])
    return Row(ee, half, float(np.mean([r.run.rms_command_accel for r in records])),
               float(np.mean([r.run.sign_reversals_per_s for r in records])))  # fmt: skip


def real_take(item: tuple) -> RunRecord:
    """One real take (path, method spec) on the default arm, homed as ``evaluate`` does."""
    from sracomp.io.recordings import load_recording

    path, spec = item
    traj, _ = load_recording(str(path), "T8", {})
    return run_take(common.default_setup(), spec, traj)


def table(title: str, rows: dict[str, dict[str, Row]], floor: str, base: str) -> dict:
    """Print one Markdown table (take → setting → Row) and return each setting's worst
    ratios ``(EE, acceleration, sign changes)`` over the takes."""
    print(f"\n### {title}\n")
    print("| take | setting | EE RMS mm | accel RMS rad/s² | sign changes /s | EE × ours | "
          "accel × floor | changes × floor |\n|---|---|---|---|---|---|---|---|")  # fmt: skip
    worst: dict[str, list[float]] = {}
    for take, by_setting in rows.items():
        ref, low = by_setting[base], by_setting[floor]
        for name, r in by_setting.items():
            ratios = [r.ee_mm / ref.ee_mm, r.accel / max(low.accel, 1e-12),
                      r.flips / max(low.flips, 1e-12)]  # fmt: skip
            shown = "" if name == floor else " | ".join(f"{x:.2f}" for x in ratios)
            ee = f"{r.ee_mm:.3f}" + ("" if np.isnan(r.ee_half) else f" ± {r.ee_half:.3f}")
            print(f"| {take} | {name} | {ee} | {r.accel:.3f} | {r.flips:.1f} | "
                  f"{shown or '– | – | –'} |")  # fmt: skip
            if name != floor:
                w = worst.setdefault(name, [0.0, 0.0, 0.0])
                worst[name] = [max(a, b) for a, b in zip(w, ratios, strict=True)]
    return worst


def summary(worst: dict[str, list[float]]) -> None:
    print("\n| setting | worst EE × ours | worst accel × floor | worst changes × floor | "
          "target met |\n|---|---|---|---|---|")  # fmt: skip
    for name, (e, a, f) in worst.items():
        met = e <= EE_RATIO and a <= SMOOTH_RATIO and f <= SMOOTH_RATIO
        print(f"| {name} | {e:.2f} | {a:.2f} | {f:.2f} | {'yes' if met else 'no'} |")


def figure(path: str, groups: dict[str, dict[str, dict[str, Row]]], names: list[str],
           base: str, floor: str) -> None:  # fmt: skip
    """The target read off: command acceleration × the floor's (x) against EE RMS × today's
    ``ours`` (y), a panel per group, a line per take through the ``ours`` settings (τ rising
    leftwards), the issue's target shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(groups), figsize=(5.5 * len(groups), 4.5), squeeze=False)
    for ax, (title, rows) in zip(axes[0], groups.items(), strict=True):
        ax.fill_between([0.05, SMOOTH_RATIO], 0.0, EE_RATIO, color="green", alpha=0.12,
                        label="target")  # fmt: skip
        for take, by_setting in rows.items():
            ref, low = by_setting[base], by_setting[floor]
            pts = [(by_setting[n].accel / max(low.accel, 1e-12), by_setting[n].ee_mm / ref.ee_mm)
                   for n in names if n in by_setting]  # fmt: skip
            ax.plot(*zip(*pts, strict=True), marker="o", label=take)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(0.1, 40.0)
        ax.set_ylim(0.8, 40.0)
        ax.set_xlabel("command acceleration RMS × oracle_rts")
        ax.set_ylabel("EE position RMS × ours (τ = 0)")
        ax.set_title(f"{title}: τ = {', '.join(n.split('=')[1] for n in names)}")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"\nwrote {path}")


def main() -> None:
    parser = common.parser(__doc__, presets="ud,lr,fb,random3d,sway,lean,twist,random6d",
                           seeds=3, conditions="datasheet,paper", jobs=True)  # fmt: skip
    parser.add_argument("--taus", default="0,0.0167,0.0333,0.05", help="τ values (s)")
    parser.add_argument("--tuned", action="store_true", help="also the tuned estimator")
    parser.add_argument("--variant", action="append", default=[],
                        help="also ours with options NAME=option:value,… (repeatable)")
    parser.add_argument("--figure", default="", help="write the trade-off figure here")
    args = parser.parse_args()
    taus = [float(x) for x in args.taus.split(",")]
    if 0.0 not in taus:
        taus.insert(0, 0.0)
    specs = settings(taus, args.tuned, args.variant)
    floor = get_method("oracle_rts")
    base = specs[0].name
    setup = common.default_setup()
    presets = args.presets.split(",")
    trajs = {p: make_trajectory(p) for p in presets}
    groups: dict[str, dict[str, dict[str, Row]]] = {}
    worst: dict[str, list[float]] = {}
    for cname in args.conditions.split(","):
        cond = get_conditions(cname)
        everyone = [floor, *specs]
        items = [(setup, spec, trajs[p], cond, s) for p in presets for spec in everyone
                 for s in range(args.seeds)]  # fmt: skip
        records = iter(run_many(items, max(1, args.jobs)))
        rows = {p: {spec.name: row_of([next(records) for _ in range(args.seeds)])
                    for spec in everyone} for p in presets}  # fmt: skip
        groups[cname] = rows
        for name, w in table(f"{cname} conditions, seeds 0–{args.seeds - 1}", rows,
                             floor.name, base).items():  # fmt: skip
            worst[name] = [max(a, b) for a, b in zip(worst.get(name, [0.0] * 3), w, strict=True)]
    takes = sorted(common.REAL_TAKES.iterdir())
    everyone = [floor, *specs]
    from sracomp.app.pool import map_items

    done = iter(map_items(real_take, [(p, s) for p in takes for s in everyone], max(1, args.jobs)))
    real = {p.name: {s.name: row_of([next(done)]) for s in everyone} for p in takes}
    groups["real takes"] = real
    for name, w in table("the real takes (recorded conditions, Gen3 lite)", real, floor.name,
                         base).items():  # fmt: skip
        worst[name] = [max(a, b) for a, b in zip(worst.get(name, [0.0] * 3), w, strict=True)]
    print("\n### Every take above\n")
    summary(worst)
    if args.figure:
        figure(args.figure, groups, [s.name for s in specs if s.name.startswith("ours")], base,
               floor.name)  # fmt: skip


if __name__ == "__main__":
    main()

"""What a wrong mount costs: RMS EE position error against a mount error on each axis.

Usage: python -m benchmarks.experiments.mount_sensitivity [--presets random6d,sway] [--seeds 3]
       [--conditions datasheet] [--figure docs/images/mount_sensitivity.png] [--json]

The simulated arm sits on a *true* mount that differs from the one the controller is
configured with (``[conditions] mount_error``) by a shift of 0–2 cm along one Σ_H axis or a
rotation of 0–5° about one; errors are measured from where the EE really was at homing. Each
cell is the mean over ``--seeds`` sensor-noise seeds (gen3lite, right shoulder), for ours and
rjm, so a lab can read off how accurately it must know the mount.
"""

from __future__ import annotations

import dataclasses
import json
import sys

import numpy as np

from benchmarks import common
from sracomp.evaluation.experiments import run_many
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions

SHIFTS_CM = (0.0, 0.5, 1.0, 2.0)
ANGLES_DEG = (0.0, 1.0, 2.0, 3.0, 5.0)
AXES = ("x", "y", "z")
METHODS = ("ours", "rjm")


def sweep(presets: list[str], seeds: int, conditions: str, jobs: int = 1) -> list[dict]:
    setup = common.default_setup()
    base = get_conditions(conditions)
    cells, items = [], []
    for preset in presets:
        traj = make_trajectory(preset)
        for kind, sizes in (("shift", SHIFTS_CM), ("rotation", ANGLES_DEG)):
            for a, axis in enumerate(AXES):
                for size in sizes:
                    err = [0.0] * 6
                    err[a if kind == "shift" else 3 + a] = size / 100 if kind == "shift" else size
                    cond = dataclasses.replace(base, mount_error=tuple(err))
                    for method in METHODS:
                        cells.append({"preset": preset, "kind": kind, "axis": axis,
                                      "size": size, "method": method})  # fmt: skip
                        items += [(setup, method, traj, cond, s) for s in range(seeds)]
    print(f"… {len(items)} runs on {jobs} process(es)", file=sys.stderr)
    records = run_many(items, jobs)
    rows = []
    for k, cell in enumerate(cells):
        rms = [rec.run.rms_pos for rec in records[k * seeds:(k + 1) * seeds]]
        rows.append({**cell, "rms_mm": 1000 * float(np.mean(rms))})
    return rows


def table(rows: list[dict]) -> str:
    out = []
    for preset in dict.fromkeys(r["preset"] for r in rows):
        for kind, unit in (("shift", "cm"), ("rotation", "°")):
            sizes = sorted({r["size"] for r in rows if r["kind"] == kind})
            out.append(f"\n{preset}, mount {kind} — RMS EE position error (mm)\n")
            out.append("| method, axis | " + " | ".join(f"{s:g} {unit}" for s in sizes) + " |")
            out.append("|---" * (len(sizes) + 1) + "|")
            for method in METHODS:
                for axis in AXES:
                    cells = [
                        next(r["rms_mm"] for r in rows if r["preset"] == preset
                             and r["kind"] == kind and r["axis"] == axis and r["size"] == s
                             and r["method"] == method)
                        for s in sizes
                    ]  # fmt: skip
                    out.append(f"| {method}, {axis} | " + " | ".join(f"{c:.2f}" for c in cells))
    return "\n".join(out)


def figure(rows: list[dict], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    presets = list(dict.fromkeys(r["preset"] for r in rows))
    fig, axes = plt.subplots(len(presets), 2, figsize=(10, 3.2 * len(presets)), squeeze=False)
    styles = {"ours": "-", "rjm": "--"}
    for i, preset in enumerate(presets):
        for j, (kind, unit) in enumerate((("shift", "cm"), ("rotation", "deg"))):
            ax = axes[i][j]
            for method in METHODS:
                for axis, color in zip(AXES, ("C0", "C1", "C2"), strict=True):
                    pts = sorted((r["size"], r["rms_mm"]) for r in rows if r["preset"] == preset
                                 and r["kind"] == kind and r["axis"] == axis
                                 and r["method"] == method)  # fmt: skip
                    ax.plot(*zip(*pts, strict=True), styles[method], color=color, marker="o",
                            ms=3, label=f"{method}, {axis}")  # fmt: skip
            ax.set_xlabel(f"mount {kind} error ({unit})")
            ax.set_ylabel("RMS EE error (mm)")
            ax.set_title(f"{preset}: mount {kind}")
            ax.grid(alpha=0.3)
            if i == 0 and j == 0:
                ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = common.parser(
        __doc__, presets="random6d,sway", seeds=3, conditions="datasheet", jobs=True
    )
    parser.add_argument("--figure", help="write the figure here (PNG)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = sweep(args.presets.split(","), args.seeds, args.conditions, max(1, args.jobs))
    if args.figure:
        figure(rows, args.figure)
    print(json.dumps(rows, indent=1) if args.json else table(rows))


if __name__ == "__main__":
    main()

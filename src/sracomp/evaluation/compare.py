"""The comparison runner: presets × methods × condition sets, as a table like the paper's.

Per preset the table shows, like the paper's evaluation, ρ̄, s and e on the preset's main axis
(z for ud, y for lr and sway, x for fb) and D_E, plus sracomp's RMS / max 3-D EE error (mm), RMS
orientation error (deg), attenuation against ``none`` under the same conditions, the peak joint
speed as a fraction of its limit, and limit violations.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from sracomp.app.pool import map_items
from sracomp.compensation.methods import get_method
from sracomp.evaluation.experiments import (
    PhysicsOptions,
    RunRecord,
    Setup,
    run_experiment,
)
from sracomp.evaluation.indices import AXIS_NAMES
from sracomp.evaluation.stats import mean_interval_text
from sracomp.motion.presets import PRESETS, get_preset, make_trajectory
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.sim.conditions import Conditions


@dataclass(frozen=True)
class CompareRow:
    """One line of the comparison table (lengths in m, angles in deg)."""

    conditions: str
    preset: str
    method: str
    axis: str
    rho_initial: float
    rho_mean: float
    s: float
    e: float
    d_e: float
    rms_pos: float
    max_pos: float
    rms_rot_deg: float
    attenuation: float
    peak_speed_ratio: float
    violations: int
    oracle_ratio: float = float("nan")  # RMS / RMS(oracle) under the same conditions
    engine: str = "kinematic"
    actual_peak_speed_ratio: float = float("nan")  # physics: measured joint speed / limit
    rms_command_accel: float = 0.0  # rad/s²
    sign_reversals_per_s: float = 0.0
    #: m, the smallest clearance of the links the joints move from the standard wearer (the
    #: head over its sweep) over the run, and the body part
    clearance: float = float("nan")
    clearance_part: str = ""


def moved_clearance(rec: RunRecord) -> tuple[float, str]:
    """The smallest clearance (m) of the links the joints move over a run, and its body part
    (nan, "" without a clearance index)."""
    moved = [c for c in rec.clearance or [] if not c.mount_placed]
    if not moved:
        return float("nan"), ""
    nearest = min(moved, key=lambda c: c.distance)
    return nearest.distance, nearest.part


def row_from_record(rec: RunRecord, none_rms: float) -> CompareRow:
    """Table row of a run; ``none_rms`` is the RMS error of ``none`` under the same conditions."""
    ax = rec.main_axis
    pick = (lambda v: v[ax]) if ax is not None else (lambda v: float("nan"))
    if rec.paper is None:
        raise ValueError(f"{rec.motion} is too short for the paper's indices")
    clearance, clearance_part = moved_clearance(rec)
    return CompareRow(
        conditions=rec.conditions,
        preset=rec.motion,
        method=rec.method,
        axis=AXIS_NAMES[ax] if ax is not None else "all",
        rho_initial=pick(rec.paper.rho_initial),
        rho_mean=pick(rec.paper.rho_mean),
        s=pick(rec.paper.s),
        e=pick(rec.paper.e),
        d_e=rec.paper.d_e,
        rms_pos=rec.run.rms_pos,
        max_pos=rec.run.max_pos,
        rms_rot_deg=rec.run.rms_rot_deg,
        attenuation=none_rms / rec.run.rms_pos if rec.run.rms_pos > 0 else float("inf"),
        peak_speed_ratio=rec.run.peak_speed_ratio,
        violations=rec.run.position_violations + rec.run.velocity_violations,
        engine=rec.engine,
        actual_peak_speed_ratio=(
            float("nan")
            if rec.run.actual_peak_speed_ratio is None
            else rec.run.actual_peak_speed_ratio
        ),
        rms_command_accel=rec.run.rms_command_accel,
        sign_reversals_per_s=rec.run.sign_reversals_per_s,
        clearance=clearance,
        clearance_part=clearance_part,
    )


def validate_grid(presets: Sequence[str], methods: Sequence[str]) -> None:
    """Raise UnknownNameError before any work if a preset or method name is unknown."""
    for p in presets:
        get_preset(p)
    for m in methods:
        get_method(m)


Motion = tuple[TorsoTrajectory, int | None]  # trajectory and its main axis (None: 3-D)


@dataclass(frozen=True)
class GridBlock:
    """One condition set × motion × engine of a grid: ``none`` and the methods on it (picklable,
    so that a process pool can run it: :func:`run_block`)."""

    setup: Setup
    name: str
    motion: Motion
    methods: tuple[str, ...]
    conditions: Conditions
    engine: str
    seed: int
    physics: PhysicsOptions | None


def run_block(
    block: GridBlock, on_run: Callable[[str, str, str], None] | None = None
) -> tuple[list[CompareRow], list[RunRecord]]:
    """The rows of a block's methods (``× oracle`` filled when ``oracle`` is among them) and its
    records (``none`` first, whether listed or not: the attenuation reference);
    ``on_run(conditions, motion, method)`` after each listed run."""
    traj, axis = block.motion
    kw = {"seed": block.seed, "main_axis": axis, "engine": block.engine, "physics": block.physics}
    ref = run_experiment(block.setup, "none", traj, block.conditions, **kw)
    records = [ref]
    rows: list[CompareRow] = []
    for method in block.methods:
        rec = ref
        if method != "none":
            rec = run_experiment(block.setup, method, traj, block.conditions, **kw)
            records.append(rec)
        rows.append(row_from_record(rec, ref.run.rms_pos))
        if on_run:
            on_run(block.conditions.name, block.name, method)
    if "oracle" in block.methods:
        floor = next(r.rms_pos for r in rows if r.method == "oracle")
        rows = [
            dataclasses.replace(r, oracle_ratio=r.rms_pos / floor if floor > 0 else float("inf"))
            for r in rows
        ]
    return rows, records


def run_grid(
    setup: Setup,
    motions: Mapping[str, Motion],
    methods: Sequence[str],
    conditions: Sequence[Conditions],
    *,
    seed: int = 0,
    on_run: Callable[[str, str, str], None] | None = None,
    engines: Sequence[str] = ("kinematic",),
    physics: PhysicsOptions | None = None,
    workers: int = 1,
) -> tuple[list[CompareRow], list[RunRecord]]:
    """Run every method on every motion under every condition set (and engine).

    ``none`` is always run (the attenuation reference) even when not listed; it then appears in
    the records but not in the rows. ``× oracle`` is filled when ``oracle`` is among the methods.
    ``on_run(conditions, motion, method)`` is called after each listed run (with ``workers``
    > 1, for a block's methods when the block is done). ``workers`` > 1 runs the blocks (one
    condition set × motion × engine each) in a process pool: the same rows, in the same order.
    """
    validate_grid([], methods)
    blocks = [
        GridBlock(setup, name, motion, tuple(methods), cond, engine, seed, physics)
        for cond, (name, motion), engine in itertools.product(
            conditions, motions.items(), engines
        )
    ]

    if workers <= 1 or len(blocks) <= 1:
        outcomes = [run_block(block, on_run) for block in blocks]
    else:

        def done(_i: int, result: tuple[list[CompareRow], list[RunRecord]]) -> None:
            for row in result[0] if on_run else ():
                on_run(row.conditions, row.preset, row.method)  # type: ignore[misc]

        outcomes = map_items(run_block, blocks, workers, done)
    rows = [row for block_rows, _ in outcomes for row in block_rows]
    records = [rec for _, block_records in outcomes for rec in block_records]
    return rows, records


def run_compare(
    setup: Setup,
    presets: Sequence[str],
    methods: Sequence[str],
    conditions: Sequence[Conditions],
    *,
    seed: int = 0,
    on_run: Callable[[str, str, str], None] | None = None,
    engines: Sequence[str] = ("kinematic",),
    physics: PhysicsOptions | None = None,
    workers: int = 1,
) -> tuple[list[CompareRow], list[RunRecord]]:
    """:func:`run_grid` on named presets."""
    validate_grid(presets, methods)
    motions = {p: (make_trajectory(p), PRESETS[p].main_axis) for p in presets}
    return run_grid(
        setup,
        motions,
        methods,
        conditions,
        seed=seed,
        on_run=on_run,
        engines=engines,
        physics=physics,
        workers=workers,
    )


def run_compare_seeds(
    setup: Setup,
    presets: Sequence[str],
    methods: Sequence[str],
    conditions: Sequence[Conditions],
    seeds: Sequence[int],
    *,
    on_run: Callable[[int, str, str, str], None] | None = None,
    engines: Sequence[str] = ("kinematic",),
    physics: PhysicsOptions | None = None,
    workers: int = 1,
) -> dict[int, list[CompareRow]]:
    """:func:`run_compare` once per sensor-noise seed (the presets built once); the rows of each
    seed by seed. ``on_run(seed, conditions, motion, method)`` is called after each listed run."""
    validate_grid(presets, methods)
    motions = {p: (make_trajectory(p), PRESETS[p].main_axis) for p in presets}
    by_seed: dict[int, list[CompareRow]] = {}
    for seed in seeds:
        by_seed[seed], _ = run_grid(
            setup,
            motions,
            methods,
            conditions,
            seed=seed,
            on_run=None if on_run is None else functools.partial(on_run, seed),
            engines=engines,
            physics=physics,
            workers=workers,
        )
    return by_seed


def rows_to_markdown(rows: Sequence[CompareRow]) -> str:
    """The table as Markdown (lengths in the paper's unit, m, for ρ̄/s/e; mm for sracomp's)."""
    head = (
        "| conditions | engine | preset | method | axis | ρ̄_EI (m) | ρ̄_E (m) | s (m) | e (m) | D_E "
        "| RMS (mm) | max (mm) | rot RMS (°) | attenuation | × oracle | peak speed / limit "
        "| violations | clearance (mm) |"
    )
    sep = "|" + "---|" * 18
    lines = [head, sep]
    for r in rows:

        def m(v: float) -> str:
            return "–" if v != v else f"{v:.4f}"  # NaN for 3-D motions

        lines.append(
            f"| {r.conditions} | {r.engine} | {r.preset} | {r.method} | {r.axis} "
            f"| {m(r.rho_initial)} "
            f"| {m(r.rho_mean)} | {m(r.s)} | {m(r.e)} | {r.d_e:.4f} | {1000 * r.rms_pos:.2f} "
            f"| {1000 * r.max_pos:.2f} | {r.rms_rot_deg:.2f} | {r.attenuation:.1f}× "
            f"| {'–' if r.oracle_ratio != r.oracle_ratio else f'{r.oracle_ratio:.2f}'} "
            f"| {r.peak_speed_ratio:.2f} | {r.violations} | {clearance_text(r)} |"
        )
    return "\n".join(lines) + "\n"


def clearance_text(row: CompareRow) -> str:
    """``−88 head``: the row's smallest clearance of the moved links (mm) and its body part."""
    if row.clearance != row.clearance:
        return "–"
    return f"{1000 * row.clearance:.0f} {row.clearance_part}"


def rows_to_matrix(rows: Sequence[CompareRow], conditions: str, engine: str = "kinematic") -> str:
    """RMS EE position error (mm) as a preset × method Markdown matrix for one condition set.

    Rows repeating a (preset, method) cell — the same run under several seeds — are summarised
    as ``mean ± h`` with ``h`` the half-width of the 95 % Student-t interval of the mean
    (:func:`sracomp.evaluation.stats.mean_interval`); a cell with one row prints its value.
    """
    sub = [r for r in rows if r.conditions == conditions and r.engine == engine]
    presets = list(dict.fromkeys(r.preset for r in sub))
    methods = list(dict.fromkeys(r.method for r in sub))
    cell: dict[tuple[str, str], list[float]] = {}
    for r in sub:
        cell.setdefault((r.preset, r.method), []).append(1000.0 * r.rms_pos)
    lines = ["| preset | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
    for p in presets:
        vals = [mean_interval_text(cell[p, m]) if (p, m) in cell else "–" for m in methods]
        lines.append(f"| {p} | " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def rows_to_json(rows: Sequence[CompareRow], meta: dict[str, Any]) -> dict[str, Any]:
    """JSON-ready form of the table with run metadata."""
    return {"meta": meta, "rows": [asdict(r) for r in rows]}

"""The comparison runner: presets × methods × condition sets, as a table like the paper's.

Per preset the table shows, like the paper's evaluation, ρ̄, s and e on the preset's main axis
(z for ud, y for lr and sway, x for fb) and D_E, plus sracomp's RMS / max 3-D EE error (mm), RMS
orientation error (deg), attenuation against ``none`` under the same conditions, the peak joint
speed as a fraction of its limit, and limit violations.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from sracomp.evaluation.experiments import RunRecord, Setup, get_method, run_preset
from sracomp.evaluation.indices import AXIS_NAMES
from sracomp.motion.presets import get_preset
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


def row_from_record(rec: RunRecord, none_rms: float) -> CompareRow:
    """Table row of a run; ``none_rms`` is the RMS error of ``none`` under the same conditions."""
    ax = rec.main_axis
    pick = (lambda v: v[ax]) if ax is not None else (lambda v: float("nan"))
    if rec.paper is None:
        raise ValueError(f"{rec.motion} is too short for the paper's indices")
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
    )


def validate_grid(presets: Sequence[str], methods: Sequence[str]) -> None:
    """Raise UnknownNameError before any work if a preset or method name is unknown."""
    for p in presets:
        get_preset(p)
    for m in methods:
        get_method(m)


def run_compare(
    setup: Setup,
    presets: Sequence[str],
    methods: Sequence[str],
    conditions: Sequence[Conditions],
    *,
    seed: int = 0,
    on_run: Callable[[str, str, str], None] | None = None,
) -> tuple[list[CompareRow], list[RunRecord]]:
    """Run every combination; ``on_run(conditions, preset, method)`` is called after each run.

    ``none`` is always run (it is the attenuation reference) even when not listed; it then
    appears in the records but not in the rows.
    """
    validate_grid(presets, methods)
    rows: list[CompareRow] = []
    records: list[RunRecord] = []
    for cond in conditions:
        cond_name = cond.name
        for preset in presets:
            ref = run_preset(setup, "none", preset, cond, seed=seed)
            records.append(ref)
            for method in methods:
                rec = ref
                if method != "none":
                    rec = run_preset(setup, method, preset, cond, seed=seed)
                if rec is not ref:
                    records.append(rec)
                rows.append(row_from_record(rec, ref.run.rms_pos))
                if on_run:
                    on_run(cond_name, preset, method)
    return rows, records


def rows_to_markdown(rows: Sequence[CompareRow]) -> str:
    """The table as Markdown (lengths in the paper's unit, m, for ρ̄/s/e; mm for sracomp's)."""
    head = (
        "| conditions | preset | method | axis | ρ̄_EI (m) | ρ̄_E (m) | s (m) | e (m) | D_E "
        "| RMS (mm) | max (mm) | rot RMS (°) | attenuation | peak speed / limit | violations |"
    )
    sep = "|" + "---|" * 15
    lines = [head, sep]
    for r in rows:

        def m(v: float) -> str:
            return "–" if v != v else f"{v:.4f}"  # NaN for 3-D motions

        lines.append(
            f"| {r.conditions} | {r.preset} | {r.method} | {r.axis} | {m(r.rho_initial)} "
            f"| {m(r.rho_mean)} | {m(r.s)} | {m(r.e)} | {r.d_e:.4f} | {1000 * r.rms_pos:.2f} "
            f"| {1000 * r.max_pos:.2f} | {r.rms_rot_deg:.2f} | {r.attenuation:.1f}× "
            f"| {r.peak_speed_ratio:.2f} | {r.violations} |"
        )
    return "\n".join(lines) + "\n"


def rows_to_json(rows: Sequence[CompareRow], meta: dict[str, Any]) -> dict[str, Any]:
    """JSON-ready form of the table with run metadata."""
    return {"meta": meta, "rows": [asdict(r) for r in rows]}

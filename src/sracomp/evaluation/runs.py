"""Writing run and comparison outputs: metrics JSON, trajectory CSV, Markdown tables, figures.

Everything is computed before anything is written. A command's files are all written into a
temporary folder beside the output folder and only then moved into it (:func:`commit_files`): a
new folder is one rename; in an existing folder the command's files replace the older run's
(the older run's files this run does not write — a figure, say — are removed, so a folder never
mixes two runs) and files of other names are left alone. A failure while writing leaves the
output folder as it was.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from sracomp.body.clearance import NEAR
from sracomp.evaluation.compare import CompareRow, rows_to_json, rows_to_markdown, rows_to_matrix
from sracomp.evaluation.experiments import RunRecord
from sracomp.evaluation.indices import InputFaults, input_faults
from sracomp.io.atomic import atomic_write, commit_files, write_json, write_text
from sracomp.sim.kinematic import SimulationResult


def write_report(directory: str | Path, filename: str, lines: list[str]) -> str:
    """Write a benchmark's Markdown ``lines`` to ``directory/filename`` (the directory made if
    needed, the file atomically) and return the text, for the caller to print."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    text = "\n".join(lines) + "\n"
    write_text(out / filename, text)
    return text


def trajectory_columns(
    result: SimulationResult, rows: slice = slice(None)
) -> tuple[list[str], np.ndarray]:
    """Column names and the (M, C) array of a run's trajectory (``rows`` of it): time, true
    torso pose, joints and commands, the EE in Σ_I and Σ_B, the reference every error is
    measured from (``ref_*``: the EE's true pose in Σ_I at homing, the same on every row) and
    ``evaluated`` (1 on the rows the indices count: ``rms_pos`` is the RMS of ‖ee_p − ref_p‖
    over them)."""
    names = ["t"]
    names += [f"torso_p{a}" for a in "xyz"] + [f"torso_q{a}" for a in "wxyz"]
    names += [f"q_{j}" for j in result.joint_names] + [f"qdot_{j}" for j in result.joint_names]
    names += [f"ee_p{a}" for a in "xyz"] + [f"ee_q{a}" for a in "wxyz"]
    names += [f"ee_b_p{a}" for a in "xyz"] + [f"ee_b_q{a}" for a in "wxyz"]
    names += [f"ref_p{a}" for a in "xyz"] + [f"ref_q{a}" for a in "wxyz"] + ["evaluated"]
    t = result.t[rows]
    m = len(t)
    t_eval = result.meta.get("evaluation_from_s", result.t_home)
    data = np.column_stack(
        (
            t,
            *(a[rows] for a in (result.torso_p, result.torso_q, result.q, result.qdot,
                                result.ee_p, result.ee_q, result.ee_p_b, result.ee_q_b)),
            np.tile(result.home_ee_p, (m, 1)),
            np.tile(result.home_ee_q, (m, 1)),
            (t > t_eval).astype(np.float64),
        )
    )  # fmt: skip
    return names, data


#: Rows of trajectory.csv formatted at a time: a long run's file costs this many rows of
#: memory, not its whole table.
CSV_CHUNK = 20_000


def write_trajectory_csv(path: Path, result: SimulationResult) -> None:
    """The run's trajectory as CSV with a header row (SI units, quaternions w, x, y, z),
    written :data:`CSV_CHUNK` rows at a time."""

    def write(tmp: Path) -> None:
        with tmp.open("w", encoding="utf-8") as fh:
            for start in range(0, max(len(result.t), 1), CSV_CHUNK):
                names, data = trajectory_columns(result, slice(start, start + CSV_CHUNK))
                np.savetxt(fh, data, delimiter=",", fmt="%.9g",
                           header=",".join(names) if start == 0 else "", comments="")  # fmt: skip

    atomic_write(path, write)


def input_faults_of(result: SimulationResult) -> InputFaults:
    """Where the controller of a run refused its input (:func:`input_faults` of its log)."""
    t = result.control_t
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return input_faults(t, result.status, dt)


def run_metrics(record: RunRecord) -> dict[str, Any]:
    """metrics.json content of one run."""
    return {
        "method": record.method,
        "motion": record.motion,
        "conditions": record.conditions,
        "main_axis": None if record.main_axis is None else "xyz"[record.main_axis],
        "units": {"length": "m", "angle": "deg", "speed": "rad/s", "time": "s"},
        "paper_indices": None if record.paper is None else asdict(record.paper),
        "indices": asdict(record.run),
        "t_home": record.result.t_home,
        "reference": reference_of(record.result),
        "input_faults": asdict(input_faults_of(record.result)),
        "reach": None if record.reach is None else record.reach.as_dict(),
        "clearance": None if record.clearance is None else {
            "body": record.result.meta.get("clearance_body", ""),
            "near_m": NEAR,
            "parts": [c.as_dict() for c in record.clearance],
            # the controller's dampers (keep_clear): None when off
            "damper": None if record.damper is None else asdict(record.damper),
        },
        "meta": record.result.meta,
    }


def reference_of(result: SimulationResult) -> dict[str, Any]:
    """What every error of a run is measured from, and over which rows (metrics.json)."""
    held_offset = float(np.linalg.norm(result.held_ee_p - result.home_ee_p))
    return {
        "what": "the EE's true pose in the world (Σ_I) at the homing instant",
        "ee_p": result.home_ee_p,
        "ee_q_wxyz": result.home_ee_q,
        "t_home": result.t_home,
        "evaluation_from_s": result.meta.get("evaluation_from_s", result.t_home),
        "evaluation_to_s": float(result.t[-1]),
        "held_by_controller": {
            "ee_p": result.held_ee_p,
            "ee_q_wxyz": result.held_ee_q,
            "offset_from_reference_m": held_offset,
        },
    }


RUN_FILES = ("metrics.json", "trajectory.csv", "figure.png")
COMPARE_FILES = ("compare.md", "compare.json", "compare_seeds.md", "compare.png")


def write_run(out: str | Path, record: RunRecord, *, figure: bool = True) -> list[Path]:
    """metrics.json, trajectory.csv and (optionally) figure.png of one run into ``out`` (all
    or nothing, see :func:`commit_files`)."""
    from sracomp.evaluation.figures import run_figure

    metrics = run_metrics(record)
    files: dict[str, Callable[[Path], None]] = {
        "metrics.json": lambda p: write_json(p, metrics),
        "trajectory.csv": lambda p: write_trajectory_csv(p, record.result),
    }
    if figure:
        title = f"{record.method} on {record.motion} ({record.conditions} conditions)"
        files["figure.png"] = lambda p: run_figure(record.result, p, title)
    return commit_files(out, files, RUN_FILES)


def seeds_markdown(by_seed: dict[int, list[CompareRow]]) -> str:
    """One RMS matrix per condition set and engine over every seed's rows (mean ± 95 %)."""
    rows = [r for seed_rows in by_seed.values() for r in seed_rows]
    parts = []
    for cond, engine in dict.fromkeys((r.conditions, r.engine) for r in rows):
        parts += [f"### {cond} conditions, {engine}", "", rows_to_matrix(rows, cond, engine)]
    return "\n".join(parts)


def write_compare(
    out: str | Path,
    rows: Sequence[CompareRow],
    meta: dict[str, Any],
    *,
    figure: bool = True,
    by_seed: dict[int, list[CompareRow]] | None = None,
) -> list[Path]:
    """compare.md, compare.json and (optionally) compare.png into ``out``; with ``by_seed``
    (several seeds' rows) also compare_seeds.md, and every seed's rows in compare.json."""
    from sracomp.evaluation.figures import compare_figure

    data = rows_to_json(rows, meta)
    files: dict[str, Callable[[Path], None]] = {
        "compare.md": lambda p: write_text(p, rows_to_markdown(rows)),
        "compare.json": lambda p: write_json(p, data),
    }
    if by_seed is not None:
        data["seed_rows"] = [
            {"seed": seed, **asdict(r)} for seed, seed_rows in by_seed.items() for r in seed_rows
        ]
        files["compare_seeds.md"] = lambda p: write_text(p, seeds_markdown(by_seed))
    if figure:
        files["compare.png"] = lambda p: compare_figure(rows, p)
    return commit_files(out, files, COMPARE_FILES)

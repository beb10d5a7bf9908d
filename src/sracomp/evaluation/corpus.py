"""``sracomp evaluate``: every recording of a folder × methods × arms, one table.

Each (recording, arm, method) is one :class:`EvalJob`, run by :func:`run_job` — a plain
top-level function of picklable arguments, so the same code runs one after the other
(``jobs=1``), on this machine's cores (a process pool) or on a Dask or Ray cluster
(:func:`run_jobs`): the cluster gets the very function the pool gets. Every job homes its take
as ``replay`` does (:func:`~sracomp.motion.stillness.homing_plan`) and is scored from the one
reference every method shares on that take and arm: the EE's true pose at the homing instant.

Aggregates (:func:`summary_rows`): per arm and method, the mean ± 95 % Student-t interval of
the RMS errors across recordings — the in-reach RMS and the fraction out of reach beside them,
takes mostly out of the arm's reach apart — and every recording's own figures.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sracomp.errors import ConfigError, SracompError, one_line
from sracomp.evaluation.stats import mean_interval_text

if TYPE_CHECKING:
    from sracomp.kinematics.arm import ArmModel

#: How many points of each take's error-against-time curve a job returns (for the figure).
CURVE_POINTS = 600


@dataclass(frozen=True)
class ArmSpec:
    """An arm as ``evaluate`` names it: a built-in name or a URDF path, with optional base
    and EE frames (``path.urdf:base_link:tool0``)."""

    robot: str
    base_frame: str | None = None
    ee_frame: str | None = None

    @classmethod
    def parse(cls, text: str) -> ArmSpec:
        """``gen3lite`` | ``arm.urdf`` | ``arm.urdf:BASE:EE`` (a URDF path made absolute)."""
        parts = text.split(":")
        if len(parts) in (1, 3) and all(parts) and parts[0].endswith(".urdf"):
            # an absolute path: a cluster's workers open it in their own working directories
            parts[0] = str(Path(parts[0]).resolve())
        if len(parts) == 1:
            return cls(parts[0])
        if len(parts) == 3 and all(parts):
            return cls(parts[0], parts[1], parts[2])
        raise ConfigError(
            f"arm {text!r}: expected a built-in name, a URDF path, or PATH.urdf:BASE:EE"
        )

    def load(self) -> ArmModel:
        """The arm (a built-in one by name, else the URDF between the frames)."""
        from sracomp.kinematics.arm import ArmModel

        return ArmModel.load(self.robot, self.base_frame, self.ee_frame)

    @property
    def label(self) -> str:
        """Short name for tables: the built-in name, or the URDF's file stem."""
        return Path(self.robot).stem if self.robot.endswith(".urdf") else self.robot


@dataclass(frozen=True)
class EvalJob:
    """One run of ``evaluate``: a recording, an arm, a method (and the replay options)."""

    recording: str
    arm: ArmSpec
    method: str
    conditions: str = "recorded"
    mount: str = "right"
    segment: str = "T8"
    seed: int = 0
    formats: tuple[tuple[str, Any], ...] = ()  # replay's format options (joint, markers, …)
    clearance: str = ""  # as typed (m; "": the default 0.08; "0": none), RobotOptions'


@dataclass
class EvalOutcome:
    """What a job measured (SI: m, deg, s), or why it could not (``failed``: one line)."""

    recording: str
    arm: str
    method: str
    rms_pos: float = float("nan")
    rms_pos_in_reach: float = float("nan")
    max_pos: float = float("nan")
    rms_rot_deg: float = float("nan")
    t_home: float = float("nan")
    evaluation_from_s: float = float("nan")
    fraction_out_of_reach: float = float("nan")
    homing: str | None = None
    #: m, the smallest clearance of the links the joints move from the standard wearer (the
    #: head over its sweep), and its body part
    clearance: float = float("nan")
    clearance_part: str = ""
    failed: str | None = None
    seconds: float = 0.0
    curve_t: list[float] = field(default_factory=list)
    curve_mm: list[float] = field(default_factory=list)


#: Files beside recordings that are not data (licence notes, READMEs): skipped without a word.
NOTES = (".md", ".txt", ".rst", ".license", ".json", ".yaml", ".yml", ".png", ".pdf")


def find_recordings(folder: str | Path) -> tuple[list[Path], list[tuple[Path, str]]]:
    """The recordings in ``folder`` and its sub-folders, sorted, as absolute paths (a
    cluster's workers open them in their own working directories) — files of a replayable
    format, and ROS 2 bag folders (a ``metadata.yaml`` beside the data) — and every file or
    folder skipped with why (a ROS 2 bag folder without its data file, a format sracomp does
    not read; notes such as READMEs and licences are not listed)."""
    from sracomp.io.recordings import RECORDING_SUFFIXES

    root = Path(folder)
    if not root.is_dir():
        raise SracompError(f"{root} is not a folder")
    found: set[Path] = set()
    skipped: list[tuple[Path, str]] = []
    for path in sorted(root.rglob("*")):
        if path.is_dir():
            if (path / "metadata.yaml").exists() and not any(
                f.suffix.lower() in (".db3", ".mcap") for f in path.iterdir()
            ):
                skipped.append((path, "a ROS 2 bag folder without its data file (.mcap, .db3)"))
            continue
        suffix = path.suffix.lower()
        if suffix in RECORDING_SUFFIXES:
            bag_dir = path.parent if (path.parent / "metadata.yaml").exists() else None
            found.add(bag_dir if bag_dir is not None else path)
        elif suffix not in NOTES and path.name != "metadata.yaml" and path.name[:1] != ".":
            why = f"not a recording format sracomp reads ({suffix or 'no suffix'})"
            skipped.append((path, why))
    return sorted(p.resolve() for p in found), skipped


def run_job(job: EvalJob) -> EvalOutcome:
    """Run one job (in this process; the pool's and the cluster's workers call this too)."""

    from sracomp.app.options import RobotOptions
    from sracomp.app.setup import build_setup
    from sracomp.evaluation.compare import moved_clearance
    from sracomp.evaluation.experiments import run_take
    from sracomp.io.recordings import load_recording
    from sracomp.motion.stillness import HOME_WINDOW, homing_plan
    from sracomp.sim.conditions import get_conditions

    out = EvalOutcome(Path(job.recording).name, job.arm.label, job.method)
    start = time.perf_counter()
    try:
        traj, _ = load_recording(job.recording, job.segment, dict(job.formats))
        spec = job.arm
        options = RobotOptions(robot=spec.robot, base_frame=spec.base_frame or "",
                               ee_frame=spec.ee_frame or "", mount=job.mount,
                               clearance=job.clearance)  # fmt: skip
        # the one builder, as replay's: the posture and keep_clear of the same options
        setup = build_setup(options, say=lambda _: None, warm=False)
        cond = None if job.conditions == "recorded" else get_conditions(job.conditions)
        plan = homing_plan(traj, HOME_WINDOW)
        rec = run_take(setup, job.method, traj, cond, seed=job.seed, plan=plan)
    except SracompError as exc:
        out.failed = one_line(exc)
        out.seconds = time.perf_counter() - start
        return out
    res, run = rec.result, rec.run
    out.rms_pos, out.max_pos, out.rms_rot_deg = run.rms_pos, run.max_pos, run.rms_rot_deg
    out.rms_pos_in_reach = run.rms_pos_in_reach
    out.t_home = float(res.t_home)
    out.evaluation_from_s = float(res.meta["evaluation_from_s"])
    out.fraction_out_of_reach = rec.reach.fraction_out if rec.reach else float("nan")
    out.homing = plan.note(HOME_WINDOW)
    out.clearance, out.clearance_part = moved_clearance(rec)
    err = np.linalg.norm(res.ee_p - res.home_ee_p, axis=1) * 1000.0
    step = max(1, len(res.t) // CURVE_POINTS)
    out.curve_t = res.t[::step].tolist()
    out.curve_mm = err[::step].tolist()
    out.seconds = time.perf_counter() - start
    return out


def run_jobs(
    jobs: Sequence[EvalJob],
    *,
    workers: int = 1,
    cluster: str | None = None,
    progress: Callable[[EvalOutcome], None] | None = None,
) -> list[EvalOutcome]:
    """Every job's outcome, in the jobs' order: one after the other (``workers`` 1), on a
    process pool of ``workers``, or on the Dask (``tcp://host:port``, a scheduler address)
    or Ray (``ray://host:port``) cluster ``cluster``. ``progress`` is told of each outcome as
    it arrives."""
    if cluster is not None:
        return _on_cluster(jobs, cluster, progress)
    from sracomp.app.pool import map_items

    report = None if progress is None else (lambda _i, outcome: progress(outcome))
    return map_items(run_job, jobs, workers, report)


def check_cluster(address: str) -> None:
    """One-line ConfigError unless ``address`` names a Dask or a Ray cluster."""
    if not address.startswith(("tcp://", "ray://")):
        raise ConfigError(
            f"--cluster {address!r}: expected tcp://HOST:PORT (Dask) or ray://HOST:PORT"
        )


def _on_cluster(
    jobs: Sequence[EvalJob], address: str, progress: Callable[[EvalOutcome], None] | None
) -> list[EvalOutcome]:
    """:func:`run_job` mapped over a Dask or Ray cluster (imported here only)."""
    check_cluster(address)
    if address.startswith("ray://"):
        try:
            import ray
        except ImportError:
            raise SracompError("--cluster ray://… needs Ray: pip install 'ray[default]'") from None
        ray.init(address=address, ignore_reinit_error=True)
        remote = ray.remote(run_job)
        outcomes = ray.get([remote.remote(job) for job in jobs])
        for outcome in outcomes if progress else ():
            progress(outcome)  # type: ignore[misc]
        return list(outcomes)
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SracompError(
            "--cluster tcp://… needs Dask's scheduler client: pip install distributed"
        ) from None
    try:
        client = Client(address, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise SracompError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    with client:
        futures = client.map(run_job, list(jobs), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: dict[int, EvalOutcome] = {}
        for future in as_completed(futures):
            results[index[future.key]] = future.result()
            if progress is not None:
                progress(results[index[future.key]])
    return [results[i] for i in range(len(jobs))]


#: A take out of the arm's reach more than this fraction of its evaluated time is summarised
#: apart: no controller can hold the EE there, and its errors (metres) would drown the others.
MOSTLY_OUT = 0.5


def reach_group(o: EvalOutcome) -> str:
    """``"in reach"``, or ``"mostly out of reach"`` for a take out of reach more than
    :data:`MOSTLY_OUT` of the time."""
    frac = o.fraction_out_of_reach
    return "mostly out of reach" if np.isfinite(frac) and frac > MOSTLY_OUT else "in reach"


def summary_rows(outcomes: Iterable[EvalOutcome]) -> list[dict[str, Any]]:
    """Per arm, method and reach group (:func:`reach_group`): the recordings that ran, the mean
    ± 95 % interval of their RMS position (mm), in-reach RMS position (mm: over the rows the arm
    could reach) and orientation (deg) errors, and their mean fraction out of reach."""
    groups: dict[tuple[str, str, str], list[EvalOutcome]] = {}
    for o in outcomes:
        key = (o.arm, o.method, "in reach" if o.failed is not None else reach_group(o))
        groups.setdefault(key, []).append(o)
    rows = []
    for (arm, method, reach), group in groups.items():
        ok = [o for o in group if o.failed is None]
        pos = [1000.0 * o.rms_pos for o in ok]
        inside = [1000.0 * o.rms_pos_in_reach for o in ok if np.isfinite(o.rms_pos_in_reach)]
        rot = [o.rms_rot_deg for o in ok]
        out = [o.fraction_out_of_reach for o in ok if np.isfinite(o.fraction_out_of_reach)]
        clear = [o for o in ok if np.isfinite(o.clearance)]
        nearest = min(clear, key=lambda o: o.clearance) if clear else None
        rows.append(
            {
                "arm": arm,
                "method": method,
                "reach": reach,
                "recordings": len(ok),
                "failed": len(group) - len(ok),
                "rms_mm": mean_interval_text(pos) if pos else "–",
                "rms_in_reach_mm": mean_interval_text(inside) if inside else "–",
                "rms_deg": mean_interval_text(rot) if rot else "–",
                "out_of_reach": float(np.mean(out)) if out else None,
                "min_clearance_m": None if nearest is None else nearest.clearance,
                "min_clearance_part": "" if nearest is None else nearest.clearance_part,
                "rms_mm_mean": float(np.mean(pos)) if pos else None,
            }
        )
    return sorted(rows, key=lambda r: r["reach"] != "in reach")  # in reach first


def markdown(outcomes: Sequence[EvalOutcome]) -> str:
    """The summary table (takes mostly out of reach apart), then one row per recording (RMS
    mm / deg, homing, reach)."""
    lines = [
        "RMS EE error from the reference (the EE's true pose at homing), mean ± 95 % interval "
        "across recordings; 'in reach': over the rows the arm could reach; takes out of reach "
        f"more than {100 * MOSTLY_OUT:.0f} % of the time summarised apart; clearance: the "
        "smallest of the links the joints move from a standard wearer (the head over its "
        "sweep), and the body part",
        "",
        "| arm | method | takes | recordings | RMS mm | RMS mm in reach | out of reach | RMS ° "
        "| clearance mm |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary_rows(outcomes):
        failed = f" ({r['failed']} failed)" if r["failed"] else ""
        out = "–" if r["out_of_reach"] is None else f"{100 * r['out_of_reach']:.0f} %"
        clear = ("–" if r["min_clearance_m"] is None
                 else f"{1000 * r['min_clearance_m']:.0f} {r['min_clearance_part']}")  # fmt: skip
        lines.append(
            f"| {r['arm']} | {r['method']} | {r['reach']} | {r['recordings']}{failed} | "
            f"{r['rms_mm']} | {r['rms_in_reach_mm']} | {out} | {r['rms_deg']} | {clear} |"
        )
    lines += [
        "",
        "| recording | arm | method | RMS mm | max mm | RMS ° | homed at s | out of reach | "
        "RMS mm in reach | clearance mm |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for o in outcomes:
        if o.failed is not None:
            lines.append(f"| {o.recording} | {o.arm} | {o.method} | failed: {o.failed} ||||||||")
            continue
        lines.append(
            f"| {o.recording} | {o.arm} | {o.method} | {1000 * o.rms_pos:.2f} | "
            f"{1000 * o.max_pos:.2f} | {o.rms_rot_deg:.2f} | {o.t_home:.2f} | "
            f"{100 * o.fraction_out_of_reach:.0f} % | {1000 * o.rms_pos_in_reach:.2f} | "
            f"{1000 * o.clearance:.0f} {o.clearance_part} |"
        )
    notes = sorted({(o.recording, o.homing) for o in outcomes if o.homing})
    if notes:
        lines += ["", *[f"- {rec}: {note}" for rec, note in notes]]
    return "\n".join(lines) + "\n"


def as_json(outcomes: Sequence[EvalOutcome], meta: dict[str, Any]) -> dict[str, Any]:
    """compare.json's counterpart: the summary and every outcome (curves included)."""
    return {
        "meta": meta,
        "units": {"rms_pos": "m", "rms_pos_in_reach": "m", "max_pos": "m", "rms_rot_deg": "deg",
                  "curve_mm": "mm"},
        "summary": summary_rows(outcomes),
        "outcomes": [asdict(o) for o in outcomes],
    }


def figure(outcomes: Sequence[EvalOutcome], path: str | Path) -> None:
    """Error against time per take (one panel per recording and arm, a line per method),
    the homing instant dashed and the evaluation window shaded (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [o for o in outcomes if o.failed is None]
    panels = list(dict.fromkeys((o.recording, o.arm) for o in ok))
    if not panels:
        raise SracompError("no recording ran: nothing to draw")
    cols = min(3, len(panels))
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 3.2 * rows), squeeze=False)
    for ax, (rec, arm) in zip(axes.flat, panels, strict=False):
        first = None
        for o in ok:
            if (o.recording, o.arm) != (rec, arm):
                continue
            ax.plot(o.curve_t, o.curve_mm, lw=1.0, label=f"{o.method} {1000 * o.rms_pos:.2f}")
            first = first or o
        assert first is not None
        ax.axvline(first.t_home, color="0.3", ls="--", lw=0.8)
        ax.axvspan(first.evaluation_from_s, first.curve_t[-1], color="0.92", zorder=0)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylim(bottom=0.0)
        ax.set_title(f"{rec} · {arm}", fontsize=9)
        ax.set_xlabel("time (s)", fontsize=8)
        ax.set_ylabel("EE error (mm)", fontsize=8)
        ax.legend(fontsize=7, title="method, RMS mm", title_fontsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    fig.suptitle("EE error from the EE's pose at homing (dashed: homing; shaded: evaluated)")
    fig.tight_layout()
    fig.savefig(path, dpi=90, format="png")
    plt.close(fig)

"""The paper's experiments: a method, a torso motion and a condition set → one evaluated run.

The methods themselves (``none``, ``nbm``, ``rjm``, ``ours``, ``hqp``, ``pink``, ``oracle``, …)
are named in :mod:`sracomp.compensation.methods`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sracomp.app.setup import Setup
from sracomp.body.clearance import PartClearance
from sracomp.body.measured import measured_capsules
from sracomp.body.model import standard_body
from sracomp.compensation.clearance import run_clearance
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.compensation.estimation import KalmanTuning
from sracomp.compensation.methods import MethodSpec, get_method, method_config
from sracomp.errors import ConfigError, TrajectoryError, UnknownNameError
from sracomp.evaluation.indices import (
    INITIAL_WINDOW,
    DamperActivity,
    PaperIndices,
    RunIndices,
    damper_activity,
    paper_indices,
    run_indices,
)
from sracomp.evaluation.smoothing import SmoothedSensor
from sracomp.kinematics.reach import ReachReport, reach_report
from sracomp.motion.presets import PRESETS, make_trajectory
from sracomp.motion.stillness import (
    HOME_WINDOW,
    STILL_ROTATION_TOLERANCE,
    STILL_TOLERANCE,
    HomingPlan,
    homing_plan,
)
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.sim.conditions import Conditions
from sracomp.sim.kinematic import SimulationResult, simulate
from sracomp.spatial import quat_to_matrix


@dataclass
class PhysicsOptions:
    """Settings of the MuJoCo engine: physics rate (Hz), servo (a name of
    :data:`sracomp.sim.mujoco_sim.SERVOS` or a ``Servo`` of your own), video, live viewer,
    contacts between the arm and the wearer."""

    rate: float = 1000.0
    servo: Any = "realistic"  # str | sracomp.sim.mujoco_sim.Servo
    video: Any = None  # sracomp.sim.mujoco_sim.VideoOptions
    view: bool = False
    contacts: bool = True


@dataclass
class RunRecord:
    """One evaluated run."""

    method: str
    motion: str
    conditions: str
    main_axis: int | None
    result: SimulationResult
    paper: PaperIndices | None  # None when the motion is too short for the initial window
    run: RunIndices
    engine: str = "kinematic"
    reach: ReachReport | None = None  # could the arm reach where the motion asked (after home)
    #: the arm's clearance from the standard wearer over the run (issue 37), per body part
    clearance: list[PartClearance] | None = None
    #: how the controller's clearance (keep_clear) shaped the run; None when it was off
    damper: DamperActivity | None = None


def controller_config(setup: Setup, method: MethodSpec, conditions: Conditions) -> ControllerConfig:
    """The setup's config with the method's overrides and the conditions' period and latency."""
    return method_config(
        setup.controller,
        method,
        dt=1.0 / conditions.rate,
        latency=conditions.latency,
        pinned=setup.pinned,
    )


#: Most logged rows a run may allocate (≈ 270 bytes each: ~0.5 GB); duration × sensor rate
#: beyond it is refused before anything is allocated.
MAX_LOG_ROWS = 2_000_000
#: A long take logs fewer ground-truth rows per control step (down to one, at the control
#: instants) so that its log stays within this many rows (≈ 80 MB): a 10-min take at 250 Hz
#: (157 795 steps) would otherwise log 631 180 rows, 170 MB, for a file of 100 MB (issue 35:
#: at most twice a file's size in memory). Shorter takes (20 min at 60 Hz, 5 min at 250 Hz)
#: keep every substep.
LOG_ROWS_BUDGET = 300_000
#: Ground-truth rows per control step a run logs (unless its take is long).
SUBSTEPS = 4


def log_substeps(trajectory: TorsoTrajectory, rate: float, substeps: int = SUBSTEPS) -> int:
    """The ground-truth rows per control step (1 … ``substeps``) a run of ``trajectory`` at
    ``rate`` Hz logs: ``substeps``, or fewer when that would pass :data:`LOG_ROWS_BUDGET`."""
    steps = max(trajectory.duration * rate, 1.0)
    return int(min(substeps, max(1, LOG_ROWS_BUDGET // steps)))


def check_duration(
    trajectory: TorsoTrajectory,
    home_window: float = 0.5,
    rate: float | None = None,
    substeps: int = 1,
) -> None:
    """Raise TrajectoryError if the motion is too short to home and then compensate, or (with
    the sensor ``rate``, Hz) too long to log at ``substeps`` rows per control step."""
    if rate is not None and trajectory.duration * rate * substeps > MAX_LOG_ROWS:
        raise TrajectoryError(
            f"{trajectory.name}: {trajectory.duration:.0f} s at {rate:g} Hz would log "
            f"{trajectory.duration * rate * substeps:.3g} rows (at most {MAX_LOG_ROWS:.0e}): "
            "lower the conditions' rate or shorten the motion"
        )
    if trajectory.duration < home_window + 1.0:
        raise TrajectoryError(
            f"{trajectory.name}: the motion lasts {trajectory.duration:.3f} s; compensation "
            f"needs at least {home_window + 1.0:g} s ({home_window:g} s standing still to home)"
        )


def run_experiment(
    setup: Setup,
    method: str | MethodSpec,
    trajectory: TorsoTrajectory,
    conditions: Conditions,
    *,
    seed: int = 0,
    main_axis: int | None = None,
    substeps: int = SUBSTEPS,
    home_window: float = 0.5,
    progress: Callable[[float], None] | None = None,
    engine: str = "kinematic",
    physics: PhysicsOptions | None = None,
    home_at: float | None = None,
) -> RunRecord:
    """Simulate ``method`` (a name, or a :class:`MethodSpec` of your own, e.g. an ablation
    step) on ``trajectory`` under ``conditions`` and compute every index. ``home_at`` (s from
    the start): home then, still or not (default: at the first still window). The kinematic
    engine logs ``substeps`` ground-truth rows per control step, fewer for a long take
    (:func:`log_substeps`; ``meta["log_substeps"]`` says how many).

    ``engine`` is ``kinematic`` (the arm does what it is told) or ``mujoco`` (the physics of
    :mod:`sracomp.sim.mujoco_sim`, configured by ``physics``).
    """
    spec = method if isinstance(method, MethodSpec) else get_method(method)
    substeps = log_substeps(trajectory, conditions.rate, substeps)
    check_duration(trajectory, home_window, conditions.rate, substeps)
    config = controller_config(setup, spec, conditions)
    limits = conditions.joint_limits(setup.arm.limits)
    controller = CompensationController(setup.arm, setup.mount, config, limits, setup.body)
    sensor = _sensor(spec, conditions, config, seed)
    meta = _run_meta(setup, spec, trajectory, conditions, config, seed)
    error = conditions.mount_error_si()
    true_mount = setup.mount.perturbed(error) if np.any(error != 0.0) else None
    if true_mount is not None:
        meta["true_mount_p_hb"] = true_mount.p_hb.tolist()
    if engine == "mujoco" and true_mount is not None:
        raise ConfigError("mount_error is simulated by the kinematic engine (not mujoco)")
    if engine == "mujoco":
        from sracomp.sim.mujoco_sim import SERVOS, simulate_mujoco

        opts = physics or PhysicsOptions()
        result = simulate_mujoco(
            controller,
            trajectory,
            sensor,
            setup.q0,
            physics_rate=opts.rate,
            servo=SERVOS[opts.servo] if isinstance(opts.servo, str) else opts.servo,
            home_window=home_window,
            meta=meta,
            video=opts.video,
            view=opts.view,
            progress=progress,
            home_at=home_at,
            contacts=opts.contacts,
        )
    elif engine == "kinematic":
        result = simulate(controller, trajectory, sensor, setup.q0, substeps=substeps,
                          home_window=home_window, meta=meta, progress=progress,
                          true_mount=true_mount, home_at=home_at)  # fmt: skip
        result.meta["engine"] = "kinematic"
        result.meta["log_substeps"] = substeps
    else:
        raise UnknownNameError("engine", engine, ["kinematic", "mujoco"])
    return _evaluate(setup, spec.name, trajectory, conditions, result, main_axis, engine,
                     home_window)  # fmt: skip


def _sensor(spec: MethodSpec, conditions: Conditions, config: ControllerConfig,
            seed: int) -> Any:  # fmt: skip
    """What the method senses: the truth (the oracles), the suit smoothed offline (the RTS
    oracle), or the conditions' suit."""
    if spec.sensing == "truth":
        return conditions.ideal_sensor()
    if spec.sensing == "smoothed":
        return SmoothedSensor(conditions.sensor(seed=seed), KalmanTuning.of(config))
    return conditions.sensor(seed=seed)


def _run_meta(
    setup: Setup,
    spec: MethodSpec,
    trajectory: TorsoTrajectory,
    conditions: Conditions,
    config: ControllerConfig,
    seed: int,
) -> dict[str, Any]:
    """What a run's metrics.json says it ran."""
    return {
        "method": spec.name,
        "method_description": spec.description,
        "motion": trajectory.name,
        "motion_source": trajectory.source,
        "conditions": dataclasses.asdict(conditions),
        "controller": dataclasses.asdict(config),
        "arm": setup.arm.name,
        "mount": setup.mount.side,
        "mount_p_hb": setup.mount.p_hb.tolist(),
        "q0": [float(x) for x in setup.q0],
        "seed": seed,
    }


def _evaluate(setup: Setup, method: str, trajectory: TorsoTrajectory, conditions: Conditions,
              result: SimulationResult, main_axis: int | None, engine: str,
              home_window: float) -> RunRecord:  # fmt: skip
    """Every index of a simulated run, from the reference (the EE's true pose at homing)."""
    if not np.all(np.isfinite(result.home_ee_p)):
        raise TrajectoryError(
            f"{trajectory.name}: the torso never stood still for {home_window:g} s (within "
            f"{1000 * STILL_TOLERANCE:g} mm and {math.degrees(STILL_ROTATION_TOLERANCE):g}° "
            "of the window's mean), so the controller never homed and compensated nothing"
        )
    t_eval = evaluation_start(result, trajectory.recorded)
    result.meta["evaluation_from_s"] = t_eval
    paper = paper_indices(result.t, result.ee_p) if t_eval == INITIAL_WINDOW else None
    run = run_indices(
        result.t, result.ee_p, result.ee_q, result.q, result.qdot, result.limits, t_eval,
        result.home_ee_p, result.home_ee_q,
    )  # fmt: skip
    result.meta["errors_from"] = (
        "the reference: the EE's true pose in the world at the homing instant (the same for "
        "every method on a motion; see metrics.json 'reference')"
    )
    if result.qvel_actual is not None:
        ratio = float(np.max(np.abs(result.qvel_actual) / result.limits.velocity))
        run = dataclasses.replace(run, actual_peak_speed_ratio=ratio)
    reach = _reach(setup, result)
    # the RMS over the evaluated rows the arm could reach (a walk leaves the workspace)
    after = result.t >= result.t_home
    reachable = np.zeros(len(result.t), dtype=bool)
    reachable[after] = reach.in_reach
    keep = reachable & (result.t > t_eval)
    err = np.linalg.norm(result.ee_p[keep] - result.home_ee_p, axis=1)
    run = dataclasses.replace(
        run, rms_pos_in_reach=float(np.sqrt(np.mean(err**2))) if len(err) else math.nan
    )
    damper = None
    if result.meta.get("controller", {}).get("keep_clear"):
        damper = damper_activity(result.t, result.ee_p, result.home_ee_p, result.control_t,
                                 result.status, t_eval)  # fmt: skip
    return RunRecord(method=method, motion=trajectory.name, conditions=conditions.name,
                     main_axis=main_axis, result=result, paper=paper, run=run, engine=engine,
                     reach=reach, clearance=_clearance(setup, result, trajectory),
                     damper=damper)  # fmt: skip


#: What a run's clearance index measured from (metrics.json ``meta.clearance_body``).
CLEARANCE_BODY = {
    "standard": "a standard wearer 1.75 m (Winter's proportions), the head over its sweep "
                "(yaw ±70°, pitch ±30°); the arm's links as 4 cm capsules",
    "measured": "the wearer's own head, neck and arms as the take measured them, on the "
                "standard 1.75 m trunk and support; the arm's links as 4 cm capsules",
}  # fmt: skip
#: The clearance is read off the logged joints at most this often (Hz): 60 Hz rows of a run
#: whose log is denser (substeps, physics) — the arm moves a few mm between them.
CLEARANCE_RATE = 60.0


def _clearance(setup: Setup, result: SimulationResult,
               trajectory: TorsoTrajectory) -> list[PartClearance]:  # fmt: skip
    """The run's clearance from the standard body (1.75 m, the head over its sweep; the
    links as 4 cm capsules) or, where the take measured them, the wearer's own head, neck and
    arms (:mod:`sracomp.body.measured`, at the true torso pose of each row):
    :func:`sracomp.compensation.clearance.run_clearance` on the log's rows at
    :data:`CLEARANCE_RATE` at most (each part's series kept on ``result`` for the figure)."""
    stride = 1 if len(result.t) < 2 else max(1, round(1.0 / (CLEARANCE_RATE * result.dt_log)))
    body = standard_body(arm_side=setup.mount.side, mount_p_hb=setup.mount.p_hb)
    t = result.t[::stride]
    measured = None
    segments, head_q = trajectory.body_at(trajectory.t[0] + t)
    result.meta["clearance_body"] = CLEARANCE_BODY["standard" if segments is None else "measured"]
    if segments is not None:
        p_h, q_h = result.torso_p[::stride], result.torso_q[::stride]
        measured = np.array([measured_capsules(p_h[i], q_h[i], segments[i],
                                               None if head_q is None else head_q[i])
                             for i in range(len(t))])  # fmt: skip
    result.clearance_t, result.clearance = t, {}
    return run_clearance(setup.arm, setup.mount, t, result.q[::stride], body, setup.arm_links,
                         measured=measured, series=result.clearance)  # fmt: skip


def _reach(setup: Setup, result: SimulationResult) -> ReachReport:
    """Could the arm reach where the motion asked after homing (computed once per motion and
    homing: every method run on it shares the memo)."""
    after = result.t >= result.t_home
    home = int(np.argmax(after))
    key = (
        hashlib.sha1(result.torso_p.tobytes() + result.torso_q.tobytes()).hexdigest(),
        result.t_home,
        tuple(np.round(result.home_ee_p, 9)),
    )
    reach = setup.reach_memo.get(key)
    if reach is None:
        reach = setup.reach_memo[key] = reach_report(
            setup.reach_shell,
            setup.mount,
            result.t[after],
            result.torso_p[after],
            result.torso_q[after],
            result.home_ee_p,
            result.torso_p[home],
            pose=(setup.arm, result.q[home], quat_to_matrix(result.home_ee_q)),
        )
    return reach


def evaluation_start(result: SimulationResult, recorded: bool = False) -> float:
    """Start of the evaluation window (s; every logged row after it is evaluated). A preset
    (every one stands still for 3 s first): the paper's initial window t ≤ 3 s, when the run
    homed within it and lasts at least a second beyond it. A recording (``recorded``), or a
    run that homed later: the homing instant — a real take moves whenever it likes, and the
    errors count from the moment the arm holds the EE, without the paper's indices."""
    if not recorded and result.t_home <= INITIAL_WINDOW and result.t[-1] > INITIAL_WINDOW + 1.0:
        return INITIAL_WINDOW
    return float(result.t_home)


def preview_reach(setup: Setup, trajectory: TorsoTrajectory) -> ReachReport:
    """Before a run: the reach the motion needs with the EE held where q0 puts it at the
    trajectory's first pose (the run's own report uses the pose it actually homed on)."""
    p0, q0 = trajectory.p[0], trajectory.q[0]
    ee_b, ee_rb = setup.arm.fk(setup.q0)
    ee_home, ee_r = setup.mount.ee_in_world(p0, quat_to_matrix(q0), ee_b, ee_rb)
    return reach_report(
        setup.reach_shell,
        setup.mount,
        trajectory.t - trajectory.t[0],
        trajectory.p,
        trajectory.q,
        ee_home,
        p0,
        pose=(setup.arm, setup.q0, ee_r),
    )


#: One run of :func:`run_many`: setup, method, trajectory, conditions, sensor-noise seed.
RunItem = tuple[Setup, "str | MethodSpec", TorsoTrajectory, Conditions, int]


def _run_item(item: RunItem) -> RunRecord:
    setup, method, trajectory, conditions, seed = item
    return run_experiment(setup, method, trajectory, conditions, seed=seed)


def run_many(
    items: Sequence[RunItem], workers: int = 1, progress: Callable[[int], None] | None = None
) -> list[RunRecord]:
    """:func:`run_experiment` of each item on ``workers`` processes
    (:func:`sracomp.app.pool.map_items`): the records one after the other would give,
    in the items' order; ``progress(index)`` as each is done. For the benchmarks' batches."""
    from sracomp.app.pool import map_items

    tell = None if progress is None else (lambda i, _rec: progress(i))
    return map_items(_run_item, list(items), workers, tell)


def run_take(
    setup: Setup,
    method: str | MethodSpec,
    trajectory: TorsoTrajectory,
    conditions: Conditions | None = None,
    *,
    seed: int = 0,
    plan: HomingPlan | None = None,
    engine: str = "kinematic",
    physics: PhysicsOptions | None = None,
) -> RunRecord:
    """:func:`run_experiment` on a recorded take as ``evaluate`` runs it: its own samples
    (``recorded`` conditions unless given), homed at its first still window (``plan``: the
    take's :func:`~sracomp.motion.stillness.homing_plan`, if already made), on ``engine``."""
    from sracomp.io.recordings import recorded_conditions

    cond = recorded_conditions(trajectory) if conditions is None else conditions
    plan = homing_plan(trajectory, HOME_WINDOW) if plan is None else plan
    return run_experiment(setup, method, trajectory, cond, seed=seed, home_at=plan.home_at,
                          engine=engine, physics=physics)  # fmt: skip


def run_preset(
    setup: Setup,
    method: str,
    preset: str,
    conditions: Conditions,
    *,
    seed: int = 0,
    progress: Callable[[float], None] | None = None,
    engine: str = "kinematic",
    physics: PhysicsOptions | None = None,
) -> RunRecord:
    """:func:`run_experiment` on a named preset (its main axis recorded for the tables)."""
    traj = make_trajectory(preset)
    return run_experiment(
        setup,
        method,
        traj,
        conditions,
        seed=seed,
        main_axis=PRESETS[preset].main_axis,
        progress=progress,
        engine=engine,
        physics=physics,
    )

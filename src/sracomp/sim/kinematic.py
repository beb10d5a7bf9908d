"""Kinematic simulator of the human–SRA system.

The arm does exactly what it is told: the joint command θ̇ of control step k is held until the
next sample arrives (one control period Δt on a regular stream) and integrated,
``θ(k+1) = θ(k) + H Δθ`` with ``Δθ = θ̇ Δt`` (the activation H is already applied by the
controller). Ground truth — the paper's optical tracker — is the EE pose
in Σ_I computed from the *true* torso pose: ``T_E^I = T_H^I(t) · T_B^H · T_E^B(θ(t))``, logged
``substeps`` times per control period.

Homing: the controller records Σ_H,t0 once the user has stood still for ``home_window`` seconds,
from the mean of that still window (the paper records it once the user "stands firmly"); until
then the arm holds still. Errors are measured from where the EE truly was at that instant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sracomp.compensation.controller import CompensationController
from sracomp.kinematics.arm import JointLimits
from sracomp.kinematics.mount import Mount
from sracomp.motion.sensor import Sampler
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.sim.loop import control_loop, sense
from sracomp.spatial import FloatArray, matrix_to_quat, quat_to_matrix


@dataclass
class SimulationResult:
    """Logged run. Rows of the ``t``-indexed arrays are the ground-truth instants.

    Attributes:
        t: (M,) time (s) from the start of the run.
        torso_p, torso_q: (M, 3) true torso position in Σ_I (m), (M, 4) orientation (w, x, y, z).
        q: (M, n) joint positions (rad); qdot: (M, n) joint velocity command in force (rad/s).
        ee_p, ee_q: (M, 3) true EE position in Σ_I (m), (M, 4) orientation (w, x, y, z).
        ee_p_b, ee_q_b: (M, 3) EE position in Σ_B (m), (M, 4) orientation in Σ_B.
        control_t: (K,) time of each control step (s); status: (K,) StepStatus values;
            sample_p: (K, 3) torso position the controller received (m, Σ_I);
            dp_e: (K, 3) the controller's Δp_E (m, Σ_H,t0, home minus current).
        t_home: time the home frame was recorded (s).
        home_ee_p, home_ee_q: the reference every error is measured from: the EE's true pose
            in Σ_I at the homing instant (m; w, x, y, z), from the true torso and mount.
        held_ee_p, held_ee_q: the EE pose in Σ_I the controller holds, from its final home
            frame (a diagnostic: its distance from the reference is the homing error).
        home_r: R_I^{H,t0} of the recorded home frame (rotates Σ_I into Σ_H,t0).
        joint_names, limits: of the controlled joints (limits as enforced in the run).
        meta: free-form description (method, preset, conditions, engine, ...).
        qvel_actual: (M, n) joint velocities the physics produced (rad/s), where there is
            physics; ``qdot`` is always the command.
        clearance_t, clearance: the clearance index's rows (s) and, per body part, the
            nearest link the joints move at each (m, surface to surface), once evaluated.
    """

    t: FloatArray
    torso_p: FloatArray
    torso_q: FloatArray
    q: FloatArray
    qdot: FloatArray
    ee_p: FloatArray
    ee_q: FloatArray
    ee_p_b: FloatArray
    ee_q_b: FloatArray
    control_t: FloatArray
    status: np.ndarray
    sample_p: FloatArray
    dp_e: FloatArray
    t_home: float
    home_ee_p: FloatArray
    home_ee_q: FloatArray
    held_ee_p: FloatArray
    held_ee_q: FloatArray
    home_r: FloatArray
    joint_names: tuple[str, ...]
    limits: JointLimits
    meta: dict[str, Any] = field(default_factory=dict)
    qvel_actual: FloatArray | None = None  # physics engines: measured joint velocities (rad/s)
    clearance_t: FloatArray | None = None
    clearance: dict[str, FloatArray] | None = None

    @property
    def dt_log(self) -> float:
        """Spacing of the ground-truth rows (s)."""
        return float(self.t[1] - self.t[0])


class _KinematicPlant:
    """The arm does exactly what it is told: θ(t) = θ(t_c) + θ̇ (t − t_c) while θ̇ is held,
    logged at the rows ``t_log`` (s) with the EE pose in Σ_B and, from the true torso, in Σ_I.
    ``trajectory``: the true torso (its own clock starts ``t_log``'s zero at its first time)."""

    def __init__(
        self,
        controller: CompensationController,
        q0: FloatArray,
        trajectory: TorsoTrajectory,
        torso_p: FloatArray,
        torso_q: FloatArray,
        t_log: FloatArray,
        t_end: float,
        mount: Mount | None = None,
    ) -> None:
        self.trajectory = trajectory
        self.arm, self.mount = controller.arm, mount or controller.mount
        self.q = q0
        self.torso_p, self.torso_q = torso_p, torso_q
        self.t_log, self.t_now, self.row = t_log, float(t_log[0]), 0
        self.t_end = t_end
        m, n = len(torso_p), self.arm.n
        self.q_log = np.empty((m, n))
        self.qdot_log = np.zeros((m, n))
        self.ee_p_b = np.empty((m, 3))
        self.ee_q_b = np.empty((m, 4))
        self.ee_p = np.empty((m, 3))
        self.ee_q = np.empty((m, 4))
        self.ws = self.arm.workspace()

    def measured_q(self) -> FloatArray:
        return self.q

    def ee_world(self) -> tuple[FloatArray, FloatArray]:
        traj = self.trajectory
        p, q, _, _ = traj.interpolate(np.array([traj.t[0] + self.t_now]))
        self.arm.update_pose(self.q, self.ws)
        pe, re = self.mount.ee_in_world(p[0], quat_to_matrix(q[0]), self.ws.p, self.ws.rot)
        return pe, matrix_to_quat(re)

    def hold(self, qdot: FloatArray, until: float) -> None:
        ws, t_log = self.ws, self.t_log
        until = min(until, self.t_end)
        while self.row < len(t_log) and t_log[self.row] < until - 1e-12:
            row = self.row
            self.row += 1
            qj = self.q + qdot * (t_log[row] - self.t_now)
            self.q_log[row] = qj
            self.qdot_log[row] = qdot
            self.arm.update_pose(qj, ws)
            self.ee_p_b[row] = ws.p
            self.ee_q_b[row] = matrix_to_quat(ws.rot)
            pe, re = self.mount.ee_in_world(
                self.torso_p[row], quat_to_matrix(self.torso_q[row]), ws.p, ws.rot
            )
            self.ee_p[row] = pe
            self.ee_q[row] = matrix_to_quat(re)
        if until > self.t_now:
            self.q = self.q + qdot * (until - self.t_now)
            self.t_now = until


def simulate(
    controller: CompensationController,
    trajectory: TorsoTrajectory,
    sensor: Sampler,
    q0: FloatArray,
    *,
    substeps: int = 4,
    home_window: float = 0.5,
    meta: dict[str, Any] | None = None,
    progress: Callable[[float], None] | None = None,
    true_mount: Mount | None = None,
    home_at: float | None = None,
) -> SimulationResult:
    """Run ``controller`` on ``trajectory`` as seen through ``sensor``, from joints ``q0``.

    ``true_mount``: where the arm is really mounted when that differs from the controller's
    configured mount (a mount error): the EE's ground truth, and so the reference the errors
    are measured from (the true EE pose at homing), use it; the controller does not know it.

    The control period is ``1 / sensor.rate``; it must equal ``controller.config.dt``.
    ``progress``, if given, is called with the fraction done every few hundred steps.
    ``home_at`` (s from the start): home then even if the torso is not still (see
    :func:`~sracomp.sim.loop.control_loop`).
    """
    samples, arrivals, nominal, period = sense(controller, trajectory, sensor)
    frac = np.arange(substeps) / substeps
    t_log = (nominal[:, None] + frac[None, :] * period).reshape(-1)
    torso_p, torso_q, _, _ = trajectory.interpolate(trajectory.t[0] + t_log)

    plant = _KinematicPlant(
        controller,
        np.array(q0, dtype=np.float64),
        trajectory,
        torso_p,
        torso_q,
        t_log,
        float(nominal[-1]) + period,
        true_mount,
    )
    log = control_loop(
        controller,
        samples,
        arrivals,
        plant,
        home_window=home_window,
        progress=progress,
        true_mount=true_mount,
        home_at=home_at,
    )
    return SimulationResult(
        t=t_log,
        torso_p=torso_p,
        torso_q=torso_q,
        q=plant.q_log,
        qdot=plant.qdot_log,
        ee_p=plant.ee_p,
        ee_q=plant.ee_q,
        ee_p_b=plant.ee_p_b,
        ee_q_b=plant.ee_q_b,
        **log.result_fields(),
        meta=dict(meta or {}),
    )

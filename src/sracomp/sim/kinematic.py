"""Kinematic simulator of the human–SRA system.

The arm does exactly what it is told: the joint command θ̇ of control step k is held for one
control period Δt and integrated, ``θ(k+1) = θ(k) + H Δθ`` with ``Δθ = θ̇ Δt`` (the activation H is
already applied by the controller). Ground truth — the paper's optical tracker — is the EE pose
in Σ_I computed from the *true* torso pose: ``T_E^I = T_H^I(t) · T_B^H · T_E^B(θ(t))``, logged
``substeps`` times per control period.

Homing: the controller records Σ_H,t0 once the user has stood still for ``home_window`` seconds,
from the mean of the samples received so far (the paper records it once the user "stands
firmly"); until then the arm holds still.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sracomp.compensation.controller import CompensationController, StepStatus
from sracomp.kinematics.arm import JointLimits
from sracomp.motion.sensor import SensorModel
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.spatial import FloatArray, matrix_to_quat, quat_normalize, quat_to_matrix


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
        home_r: R_I^{H,t0} of the recorded home frame (rotates Σ_I into Σ_H,t0).
        joint_names, limits: of the controlled joints (limits as enforced in the run).
        meta: free-form description (method, preset, conditions, engine, ...).
        qvel_actual: (M, n) joint velocities the physics produced (rad/s), where there is
            physics; ``qdot`` is always the command.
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
    home_r: FloatArray
    joint_names: tuple[str, ...]
    limits: JointLimits
    meta: dict[str, Any] = field(default_factory=dict)
    qvel_actual: FloatArray | None = None  # physics engines: measured joint velocities (rad/s)

    @property
    def dt_log(self) -> float:
        """Spacing of the ground-truth rows (s)."""
        return float(self.t[1] - self.t[0])


def mean_sample(samples: list[TorsoSample]) -> TorsoSample:
    """Average of torso samples: mean position, normalised sign-aligned mean quaternion.

    Time stamp and velocity of the last sample. For a user standing still the orientations are
    within a degree of each other, where the normalised mean equals the rotation average to
    well below the noise.
    """
    p = np.mean([s.p for s in samples], axis=0)
    ref = samples[-1].q
    qs = np.array([s.q if float(s.q @ ref) >= 0.0 else -s.q for s in samples])
    last = samples[-1]
    return TorsoSample(last.t, p, quat_normalize(qs.mean(axis=0)), last.v, last.w)


def simulate(
    controller: CompensationController,
    trajectory: TorsoTrajectory,
    sensor: SensorModel,
    q0: FloatArray,
    *,
    substeps: int = 4,
    home_window: float = 0.5,
    meta: dict[str, Any] | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Run ``controller`` on ``trajectory`` as seen through ``sensor``, from joints ``q0``.

    The control period is ``1 / sensor.rate``; it must equal ``controller.config.dt``.
    ``progress``, if given, is called with the fraction done every few hundred steps.
    """
    arm, mount = controller.arm, controller.mount
    period = 1.0 / sensor.rate
    if abs(period - controller.config.dt) > 1e-12:
        raise ValueError(
            f"controller period {controller.config.dt} s does not match the sensor's {period} s"
        )
    n = arm.n
    arrivals = sensor.arrival_times(trajectory.duration)
    samples = sensor.measure(trajectory, arrivals)
    k_total = arrivals.shape[0]
    m_total = k_total * substeps
    frac = np.arange(substeps) / substeps
    t_log = (arrivals[:, None] + frac[None, :] * period).reshape(-1)
    torso_p, torso_q, _, _ = trajectory.interpolate(trajectory.t[0] + t_log)

    q_log = np.empty((m_total, n))
    qdot_log = np.zeros((m_total, n))
    ee_p_b = np.empty((m_total, 3))
    ee_q_b = np.empty((m_total, 4))
    ee_p = np.empty((m_total, 3))
    ee_q = np.empty((m_total, 4))
    status = np.zeros(k_total, dtype=np.int64)
    dp_e = np.zeros((k_total, 3))
    sample_p = np.array([s.p for s in samples])

    ws = arm.workspace()
    q = np.array(q0, dtype=np.float64)
    homed = False
    window: list[TorsoSample] = []
    t_home = 0.0
    for k in range(k_total):
        sample = samples[k]
        if not homed:
            window.append(sample)
            cmd = np.zeros(n)
            if arrivals[k] >= home_window - 1e-9:
                controller.reset(mean_sample(window), q)
                homed, t_home = True, float(arrivals[k])
            status[k] = int(StepStatus.NOT_HOMED)
        else:
            cmd = np.array(controller.step(sample, q))
            status[k] = int(controller.status)
            dp_e[k] = controller.dp_e
        for j in range(substeps):
            row = k * substeps + j
            qj = q + cmd * (frac[j] * period)
            q_log[row] = qj
            qdot_log[row] = cmd
            arm.update_pose(qj, ws)
            ee_p_b[row] = ws.p
            ee_q_b[row] = matrix_to_quat(ws.rot)
            r_h = quat_to_matrix(torso_q[row])
            pe, re = mount.ee_in_world(torso_p[row], r_h, ws.p, ws.rot)
            ee_p[row] = pe
            ee_q[row] = matrix_to_quat(re)
        q = q + cmd * period
        if progress is not None and k % 256 == 0:
            progress(k / k_total)
    if progress is not None:
        progress(1.0)
    home_r = controller.home.r_i_h0 if controller.home is not None else np.eye(3)
    return SimulationResult(
        t=t_log,
        torso_p=torso_p,
        torso_q=torso_q,
        q=q_log,
        qdot=qdot_log,
        ee_p=ee_p,
        ee_q=ee_q,
        ee_p_b=ee_p_b,
        ee_q_b=ee_q_b,
        control_t=arrivals,
        status=status,
        sample_p=sample_p,
        dp_e=dp_e,
        t_home=t_home,
        home_r=np.array(home_r),
        joint_names=arm.joint_names,
        limits=controller.limits,
        meta=dict(meta or {}),
    )

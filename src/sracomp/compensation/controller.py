"""The compensation controller: one object used by the simulator, replay and the live loop.

``reset(sample, q)`` records the local home frame Σ_H,t0 and the EE pose; each
``step(sample, q)`` turns a new torso sample and the measured joint positions into a joint
velocity command (rad/s) held for one control period: frame transformation (Section IV-B),
solver (NBM or RJM, Section III-C, with the configured pseudo-inverse, Section IV-C), joint
clamping (Section IV-D). The paper's methods assume P1 (torso orientation unchanged since t0)
and P2 (fixed mount), as here.

Bad input never moves the arm: a step without a home frame, with a non-finite or malformed
sample or joint vector, with a time stamp that does not advance, or with an implausible jump in
torso position returns zero velocity and says why in :attr:`CompensationController.status`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntFlag

import numpy as np

from sracomp.compensation.estimation import ESTIMATORS, make_estimator
from sracomp.compensation.filtering import PINV_METHODS, PseudoInverse
from sracomp.compensation.frames import (
    HomeFrame,
    delta_p_b,
    delta_p_be,
    delta_p_e,
    delta_q,
    v_b,
)
from sracomp.compensation.limits import CLAMP_MODES, JointLimiter, LimitFlags
from sracomp.compensation.solvers import AXES, NBM, RJM, NoCompensation, Solver, TaskState
from sracomp.config import option
from sracomp.errors import ConfigError, TrajectoryError
from sracomp.kinematics.arm import ArmModel, JointLimits
from sracomp.kinematics.mount import Mount
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import FloatArray, matrix_to_quat

METHODS = ("none", "nbm", "rjm")
Gain = float | tuple[float, float, float]


class StepStatus(IntFlag):
    """What shaped the last command (several may hold at once; ``OK`` when none)."""

    OK = 0
    NEAR_SINGULARITY = 1
    VELOCITY_LIMITED = 2
    AT_JOINT_LIMIT = 4
    JOINT_FROZEN = 8
    INVALID_INPUT = 16
    REJECTED_JUMP = 32
    NOT_HOMED = 64

    @property
    def halted(self) -> bool:
        """True when the command was forced to zero because of the input."""
        forced = StepStatus.INVALID_INPUT | StepStatus.REJECTED_JUMP | StepStatus.NOT_HOMED
        return bool(self & forced)


@dataclass(frozen=True)
class ControllerConfig:
    """Every parameter of the compensation controller, with its unit and valid range."""

    method: str = option("rjm", "", "solver: none | nbm | rjm")
    dt: float = option(1.0 / 60.0, "s", "control period (the command is held this long), > 0")
    k_p: Gain = option(5.0, "1/s", "EE position feedback gain K_P (scalar or 3 values), >= 0")
    k_o: Gain = option(2.0, "1/s", "EE orientation feedback gain K_O (scalar or 3 values), >= 0")
    position_feedback: bool = option(
        False, "", "NBM only: add K_P Δp_E to the primary task (the paper's NBM has none)"
    )
    rjm_release: str = option("x", "", "RJM: orientation axis released (x | y | z; paper: x)")
    pinv: str = option("svf", "", "pseudo-inverse: svf | dls | mp")
    sigma0: float = option(0.005, "m/rad", "SVF minimum singular value σ0, > 0")
    nu: float = option(10.0, "", "SVF shape factor υ, σ0 <= υ <= 2/σ0")
    damping: float = option(0.01, "m/rad", "DLS damping factor λ, > 0")
    clamp: str = option("recover", "", "joint clamping: recover (default) | paper (freeze)")
    estimator: str = option("fd", "", "torso velocity estimate: fd | sample")
    max_torso_speed: float = option(
        3.0, "m/s", "samples implying a faster torso jump are rejected, > 0"
    )
    singularity_threshold: float = option(
        0.02, "m/rad", "report NEAR_SINGULARITY below this smallest position singular value"
    )

    def __post_init__(self) -> None:
        choices = {
            "method": METHODS,
            "rjm_release": AXES,
            "pinv": PINV_METHODS,
            "clamp": CLAMP_MODES,
            "estimator": ESTIMATORS,
        }
        for key, allowed in choices.items():
            if getattr(self, key) not in allowed:
                raise ConfigError(
                    f"{key} must be one of {', '.join(allowed)}, not {getattr(self, key)!r}"
                )
        for key in ("dt", "max_torso_speed"):
            value = getattr(self, key)
            if not (value > 0.0 and math.isfinite(value)):
                raise ConfigError(f"{key} must be a finite number > 0, got {value}")
        if not self.singularity_threshold >= 0.0:
            raise ConfigError("singularity_threshold must be >= 0")
        self.pseudo_inverse()  # validates σ0, υ, λ

    def pseudo_inverse(self) -> PseudoInverse:
        """The configured pseudo-inverse."""
        return PseudoInverse(self.pinv, self.sigma0, self.nu, self.damping)


def make_solver(config: ControllerConfig, n: int) -> Solver:
    """The solver named by ``config.method`` for an n-joint arm."""
    pinv = config.pseudo_inverse()
    if config.method == "nbm":
        return NBM(pinv, config.k_o, config.k_p, config.position_feedback)
    if config.method == "rjm":
        return RJM(pinv, config.k_p, config.k_o, config.rjm_release)
    return NoCompensation(n)


class CompensationController:
    """Keeps the EE still while the torso moves (NBM / RJM with SVF and joint clamping).

    Args:
        arm: the arm model (Jacobian in Σ_B).
        mount: torso → base transform (P2).
        config: controller parameters.
        limits: joint limits to enforce (default: the arm's own).
    """

    def __init__(
        self,
        arm: ArmModel,
        mount: Mount,
        config: ControllerConfig | None = None,
        limits: JointLimits | None = None,
    ) -> None:
        self.arm = arm
        self.mount = mount
        self.config = config or ControllerConfig()
        self.limits = limits or arm.limits
        n = arm.n
        self.solver = make_solver(self.config, n)
        self.limiter = JointLimiter(self.limits, self.config.dt, self.config.clamp)
        self.estimator = make_estimator(self.config.estimator)
        self.home: HomeFrame | None = None
        self.status = StepStatus.NOT_HOMED
        self._ws = arm.workspace()
        self._task = TaskState.zeros(n, self.config.dt)
        self._zero = np.zeros(n)
        self._cmd = np.zeros(n)
        self._p_last = np.zeros(3)
        self._t_last = -math.inf
        #: Δp_E in Σ_H,t0 (m) of the last step (home minus current).
        self.dp_e = np.zeros(3)
        #: Δε of the last step (vector part of ΔQ, Σ_B).
        self.d_eps = np.zeros(3)
        #: Smallest singular value of J_Mv at the last step (m/rad).
        self.sigma_min = math.nan

    def __repr__(self) -> str:
        return f"CompensationController(arm={self.arm!r}, solver={self.solver!r})"

    @property
    def n(self) -> int:
        """Number of controlled joints."""
        return self.arm.n

    def reset(self, sample: TorsoSample, q: FloatArray) -> None:
        """Record the home frame Σ_H,t0 from ``sample`` and the EE pose at joint positions ``q``.

        Raises:
            TrajectoryError: if the sample or the joint vector is not valid (homing on bad data
                would make every later command wrong).
        """
        q = np.asarray(q, dtype=np.float64)
        if not sample.is_valid():
            raise TrajectoryError("cannot record the home frame from an invalid torso sample")
        if q.shape != (self.n,) or not np.all(np.isfinite(q)):
            raise TrajectoryError(f"cannot home: joint vector must be {self.n} finite values")
        self.arm.update(q, self._ws)
        self.home = HomeFrame.capture(sample.t, sample.p, sample.q, self._ws.p, self._ws.rot)
        self.estimator.reset(sample)
        self.limiter.reset()
        self._p_last[:] = sample.p
        self._t_last = sample.t
        self.dp_e[:] = 0.0
        self.d_eps[:] = 0.0
        self.status = StepStatus.OK

    def _halt(self, why: StepStatus) -> FloatArray:
        self.status = why
        return self._zero

    def step(self, sample: TorsoSample, q: FloatArray) -> FloatArray:
        """The joint velocity command (rad/s) for a new torso sample and joints at ``q`` (rad).

        Returns an internal buffer, valid until the next call (copy it to keep it).
        """
        home = self.home
        if home is None:
            return self._halt(StepStatus.NOT_HOMED)
        if not sample.is_valid() or q.shape != (self.n,) or not np.all(np.isfinite(q)):
            return self._halt(StepStatus.INVALID_INPUT)
        dt = sample.t - self._t_last
        if not dt > 0.0:
            return self._halt(StepStatus.INVALID_INPUT)
        jump = math.dist(sample.p, self._p_last)
        if jump > self.config.max_torso_speed * dt:
            return self._halt(StepStatus.REJECTED_JUMP)
        if not self.estimator.update(sample):
            return self._halt(StepStatus.INVALID_INPUT)
        self._p_last[:] = sample.p
        self._t_last = sample.t

        ws, task, mount = self._ws, self._task, self.mount
        self.arm.update(q, ws)
        est = self.estimator
        # Section IV-B under P1 and P2: Δp_B = Δp_H, R_H,tk^{H,t0} = E.
        dp_b = delta_p_b(home, est.p, None, mount.p_hb)
        dp_be = delta_p_be(home, ws.p, mount.r_hb)
        self.dp_e[:] = delta_p_e(dp_b, dp_be)
        dq = delta_q(home.q_e0_b, matrix_to_quat(ws.rot))
        self.d_eps[:] = dq[1:]
        # Into Σ_B for the solver: R_B^{H,t0} = R_B^H (P1, P2).
        r_hb_t = mount.r_hb.T
        task.jac = ws.jac
        task.v_b = r_hb_t @ v_b(home, est.v)
        task.dp_e = r_hb_t @ self.dp_e
        task.d_eps = self.d_eps
        task.q = q
        qdot = self.solver.solve(task)
        if not np.all(np.isfinite(qdot)):
            return self._halt(StepStatus.INVALID_INPUT)
        self._cmd[:] = self.limiter.apply(q, qdot)

        status = StepStatus.OK
        self.sigma_min = float(np.linalg.svd(ws.jac[:3], compute_uv=False)[-1])
        if self.sigma_min < self.config.singularity_threshold:
            status |= StepStatus.NEAR_SINGULARITY
        flags = self.limiter.flags
        if flags & LimitFlags.VELOCITY:
            status |= StepStatus.VELOCITY_LIMITED
        if flags & LimitFlags.POSITION:
            status |= StepStatus.AT_JOINT_LIMIT
        if flags & LimitFlags.FROZEN:
            status |= StepStatus.JOINT_FROZEN
        self.status = status
        return self._cmd

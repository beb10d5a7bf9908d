"""The compensation controller: one object used by the simulator, replay and the live loop.

``reset(sample, q)`` records the local home frame Σ_H,t0 and the EE pose; each
``step(sample, q)`` turns a new torso sample and the measured joint positions into a joint
velocity command (rad/s) held for one control period: frame transformation (Section IV-B),
solver (NBM or RJM, Section III-C, with the configured pseudo-inverse, Section IV-C; or the
strict hierarchical QP, or Pink), joint clamping (Section IV-D). The paper's methods assume P1
(torso orientation unchanged since t0) and P2 (fixed mount). With ``rotation`` the full
floating-base model is used instead of P1 (the base Jacobian J_B with ω_B and −p̃_BE), and with
``predict`` the torso estimate is predicted past the sensor latency and over the control
period.

Bad input never moves the arm: a step without a home frame, with a non-finite or malformed
sample or joint vector, with a time stamp that does not advance, or with an implausible jump in
torso position returns zero velocity and says why in :attr:`CompensationController.status`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntFlag
from typing import ClassVar

import numpy as np

from sracomp.compensation import fastpath
from sracomp.compensation.estimation import (
    ESTIMATORS,
    ImmTuning,
    TorsoState,
    make_estimator,
    quat_log,
)
from sracomp.compensation.filtering import PINV_METHODS, PseudoInverse
from sracomp.compensation.frames import (
    HomeFrame,
    base_jacobian_twist,
    delta_p_b,
    delta_p_be,
    delta_p_e,
    delta_q,
    delta_q_home,
    v_b,
)
from sracomp.compensation.limits import CLAMP_MODES, HEADROOM, JointLimiter, LimitFlags
from sracomp.compensation.solvers import AXES, NBM, RJM, NoCompensation, Solver, TaskState
from sracomp.config import option
from sracomp.errors import ConfigError, TrajectoryError
from sracomp.kinematics.arm import ArmModel, JointLimits
from sracomp.kinematics.mount import Mount
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import (
    FloatArray,
    matrix_to_quat,
    quat_angle,
    quat_conjugate,
    quat_multiply,
    quat_to_matrix,
)

SOLVERS = ("none", "nbm", "rjm", "hqp", "pink")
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

    @classmethod
    def of(cls, bits: int) -> StepStatus:
        """The status with these bits (cached: the hot path calls it every step)."""
        status = _STATUS_CACHE.get(bits)
        if status is None:
            status = _STATUS_CACHE[bits] = cls(bits)
        return status

    @property
    def halted(self) -> bool:
        """True when the command was forced to zero because of the input."""
        forced = StepStatus.INVALID_INPUT | StepStatus.REJECTED_JUMP | StepStatus.NOT_HOMED
        return bool(self & forced)


_STATUS_CACHE: dict[int, StepStatus] = {}


@dataclass(frozen=True)
class ControllerConfig:
    """Every parameter of the compensation controller, with its unit and valid range."""

    #: Keys of earlier releases, for a one-line error that names the new one.
    RENAMED_KEYS: ClassVar[dict[str, str]] = {"method": "solver"}

    solver: str = option("rjm", "", "solver: none | nbm | rjm | hqp | pink")
    dt: float = option(1.0 / 60.0, "s", "control period (the command is held this long), > 0")
    k_p: Gain = option(5.0, "1/s", "EE position feedback gain K_P (scalar or 3 values), >= 0")
    k_o: Gain = option(2.0, "1/s", "EE orientation feedback gain K_O (scalar or 3 values), >= 0")
    position_feedback: bool = option(
        False, "", "NBM only: add K_P Δp_E to the primary task (the paper's NBM has none)"
    )
    rjm_release: str = option(
        "x", "", "RJM: orientation axis released (x | y | z | auto; the paper: x)"
    )
    pinv: str = option("svf", "", "pseudo-inverse: svf | dls | mp")
    sigma0: float = option(0.005, "m/rad", "SVF minimum singular value σ0, > 0")
    nu: float = option(10.0, "", "SVF shape factor υ, σ0 <= υ <= 2/σ0")
    damping: float = option(0.01, "m/rad", "DLS damping factor λ, > 0")
    clamp: str = option("recover", "", "joint clamping: recover (default) | paper (freeze)")
    estimator: str = option("fd", "", "torso motion estimate: fd | sample | kalman | imm")
    rotation: bool = option(
        False, "", "compensate torso rotation (full floating-base model); false assumes P1"
    )
    predict: bool = option(
        False, "", "predict the torso past the sensor latency and over the control period"
    )
    latency: float = option(0.0, "s", "sensor latency to predict past (with predict), >= 0")
    kf_process_pos: float = option(0.1, "m²/s⁵", "Kalman white-jerk PSD of the position, > 0")
    kf_meas_pos: float = option(0.001, "m", "Kalman position measurement noise, > 0")
    kf_process_rot: float = option(0.03, "rad²/s⁵", "Kalman white-jerk PSD of the rotation, > 0")
    kf_meas_rot: float = option(0.0035, "rad", "Kalman orientation measurement noise, > 0")
    imm_static_walk: float = option(1e-9, "m²/s", "IMM: random walk of the static model, > 0")
    imm_stay: float = option(0.99, "", "IMM: probability of staying in a mode per sample")
    posture_gain: float = option(1.0, "1/s", "HQP: gain of the posture level, >= 0")
    pink_position_cost: float = option(1.0, "1/m", "Pink FrameTask position cost, > 0")
    pink_orientation_cost: float = option(0.1, "1/rad", "Pink FrameTask orientation cost, >= 0")
    pink_posture_cost: float = option(1e-3, "1/rad", "Pink PostureTask cost, >= 0")
    pink_solver: str = option("daqp", "", "QP backend of Pink (a qpsolvers name)")
    home_refine: bool = option(
        False, "", "keep averaging the home pose while the user still stands still after homing"
    )
    home_refine_tolerance: float = option(
        0.004, "m", "home refinement ends at a sample this far from the running mean, > 0"
    )
    home_refine_tolerance_deg: float = option(
        1.0, "deg", "... or turned this far from the running mean orientation, > 0"
    )
    max_torso_speed: float = option(
        3.0, "m/s", "samples implying a faster torso jump are rejected, > 0"
    )
    singularity_threshold: float = option(
        0.02, "m/rad", "report NEAR_SINGULARITY below this smallest position singular value"
    )

    def __post_init__(self) -> None:
        choices = {
            "solver": SOLVERS,
            "rjm_release": (*AXES, "auto"),
            "pinv": PINV_METHODS,
            "clamp": CLAMP_MODES,
            "estimator": ESTIMATORS,
        }
        for key, allowed in choices.items():
            if getattr(self, key) not in allowed:
                raise ConfigError(
                    f"{key} must be one of {', '.join(allowed)}, not {getattr(self, key)!r}"
                )
        for key in ("dt", "max_torso_speed", "home_refine_tolerance", "home_refine_tolerance_deg"):
            value = getattr(self, key)
            if not (value > 0.0 and math.isfinite(value)):
                raise ConfigError(f"{key} must be a finite number > 0, got {value}")
        for key in (
            "singularity_threshold",
            "latency",
            "posture_gain",
            "pink_orientation_cost",
            "pink_posture_cost",
        ):
            if not (getattr(self, key) >= 0.0 and math.isfinite(getattr(self, key))):
                raise ConfigError(f"{key} must be a finite number >= 0")
        if not self.pink_position_cost > 0.0:
            raise ConfigError("pink_position_cost must be > 0")
        self.pseudo_inverse()  # validates σ0, υ, λ
        self.kalman_tuning()

    @property
    def compiled_path_applies(self) -> bool:
        """True if the compiled hot path covers this configuration (see fastpath)."""
        return self.solver in ("none", "nbm", "rjm") and self.rjm_release != "auto"

    def pseudo_inverse(self) -> PseudoInverse:
        """The configured pseudo-inverse."""
        return PseudoInverse(self.pinv, self.sigma0, self.nu, self.damping)

    def kalman_tuning(self) -> ImmTuning:
        """The configured Kalman/IMM filter noise parameters."""
        return ImmTuning(
            self.kf_process_pos,
            self.kf_meas_pos,
            self.kf_process_rot,
            self.kf_meas_rot,
            self.imm_static_walk,
            self.imm_stay,
        )


def make_solver(config: ControllerConfig, arm: ArmModel, limits: JointLimits) -> Solver:
    """The solver named by ``config.solver``."""
    pinv = config.pseudo_inverse()
    if config.solver == "nbm":
        return NBM(pinv, config.k_o, config.k_p, config.position_feedback)
    if config.solver == "rjm":
        return RJM(pinv, config.k_p, config.k_o, config.rjm_release)
    if config.solver == "hqp":
        from sracomp.compensation.hqp import HQP

        return HQP(config.k_p, config.k_o, config.posture_gain)
    if config.solver == "pink":
        from sracomp.compensation.pink_ik import PinkSolver

        return PinkSolver(
            arm,
            limits,
            config.pink_position_cost,
            config.pink_orientation_cost,
            config.pink_posture_cost,
            config.pink_solver,
        )
    return NoCompensation(arm.n)


class CompensationController:
    """Keeps the EE still while the torso moves (NBM / RJM / HQP / Pink, SVF, joint limits).

    NBM, RJM and ``none`` — with any estimator, prediction, rotation compensation and home
    refinement — run on a compiled hot path (:mod:`sracomp.compensation.fastpath`) when numba
    is installed; HQP and Pink use the compiled estimators. ``compiled=False`` forces the
    straightforward implementation (the reference the compiled path is tested against).

    Args:
        arm: the arm model (Jacobian in Σ_B).
        mount: torso → base transform (P2).
        config: controller parameters.
        limits: joint limits to enforce (default: the arm's own).
        compiled: use the compiled hot path where it applies.
    """

    def __init__(
        self,
        arm: ArmModel,
        mount: Mount,
        config: ControllerConfig | None = None,
        limits: JointLimits | None = None,
        *,
        compiled: bool = True,
    ) -> None:
        self.arm = arm
        self.mount = mount
        self.config = config or ControllerConfig()
        self.limits = limits or arm.limits
        n = arm.n
        self.solver = make_solver(self.config, arm, self.limits)
        self.limiter = JointLimiter(self.limits, self.config.dt, self.config.clamp)
        self.estimator = make_estimator(
            self.config.estimator, self.config.kalman_tuning(), compiled=compiled
        )
        self._home: HomeFrame | None = None
        self.status = StepStatus.NOT_HOMED
        self._ws = arm.workspace()
        self._task = TaskState.zeros(n, self.config.dt)
        self._zero = np.zeros(n)
        self._zero3 = np.zeros(3)
        self._cmd = np.zeros(n)
        self._p_last = np.zeros(3)
        self._t_last = -math.inf
        self._now = TorsoState()
        self._next = TorsoState()
        self._q_hb = matrix_to_quat(mount.r_hb)
        self._refining = False
        self._home_n = 0
        self._home_sum_p = np.zeros(3)
        self._home_sum_q = np.zeros(4)
        self._diag = np.zeros(7)
        self._raw = np.zeros(n)
        #: Δp_E in Σ_H,t0 (m) of the last step (home minus current).
        self.dp_e = self._diag[0:3]
        #: Δε of the last step (vector part of ΔQ, Σ_B).
        self.d_eps = self._diag[3:6]
        #: Smallest singular value of J_Mv at the last step (m/rad).
        self.sigma_min = math.nan
        self._fast = None
        if compiled and fastpath.available() and self.config.compiled_path_applies:
            rows = self.solver.rows if isinstance(self.solver, RJM) else (0, 1, 2, 4, 5)
            ip, fp = fastpath.pack_params(self.config, n, rows, arm.base_is_root, HEADROOM)
            self._fast = (
                ip,
                fp,
                np.zeros(fastpath.H_SIZE),  # home and fixed transforms
                np.zeros(fastpath.E_SIZE),  # last sample, estimator, home refinement
                np.vstack((self.limits.lower, self.limits.upper, self.limits.velocity)),
                fastpath.workspace(n),
            )
            self._no_v = np.zeros(3)
            self._home_seen = 1.0  # samples in the home pose the HomeFrame object reflects

    @property
    def home(self) -> HomeFrame | None:
        """The home frame Σ_H,t0 (refined while the user still stands still, if configured)."""
        if self._fast is not None and self._home is not None:
            est = self._fast[3]
            if est[fastpath.E_HN] != self._home_seen:  # the compiled path refined it
                self._home_seen = float(est[fastpath.E_HN])
                h = self._home
                t0, p_h0, r_i_h0, q_h0 = fastpath.home_from_state(self._fast[2], h.t0)
                self._home = HomeFrame(t0, p_h0, r_i_h0, q_h0, h.p_e0_b, h.q_e0_b)
        return self._home

    @home.setter
    def home(self, value: HomeFrame | None) -> None:
        self._home = value

    def __repr__(self) -> str:
        return f"CompensationController(arm={self.arm!r}, solver={self.solver!r})"

    @property
    def n(self) -> int:
        """Number of controlled joints."""
        return self.arm.n

    def warm_up(self, q: FloatArray) -> None:
        """Run one homing and two steps on a synthetic still torso at joints ``q``, then forget
        them (no home frame): the compiled kernels are loaded (or compiled, once per
        installation) before the first real step, so that step takes no longer than the others.
        """
        still = TorsoSample(0.0, np.array([0.0, 0.0, 1.3]), np.array([1.0, 0.0, 0.0, 0.0]))
        q = np.array(q, dtype=np.float64)
        self.reset(still, q)
        for k in (1, 2):
            self.step(TorsoSample(k * self.config.dt, still.p.copy(), still.q.copy()), q)
        self._home = None
        self.status = StepStatus.NOT_HOMED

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
        home = HomeFrame.capture(sample.t, sample.p, sample.q, self._ws.p, self._ws.rot)
        self._home = home
        self._refining = self.config.home_refine
        self._home_n = 1
        self._home_sum_p = np.array(sample.p, dtype=np.float64)
        self._home_sum_q = np.array(home.q_h0)
        self.estimator.reset(sample)
        self.limiter.reset()
        self.solver.reset()
        self._task.q_ref = q.copy()
        self._p_last[:] = sample.p
        self._t_last = sample.t
        self.dp_e[:] = 0.0
        self.d_eps[:] = 0.0
        if self._fast is not None:
            ip, fp, home_arr, est, _, _ = self._fast
            fastpath.pack_home(
                home,
                self.mount.r_hb,
                self.mount.p_hb,
                self.arm.base_rotation_in_root(),
                self.arm.base_position_in_root(),
                home_arr,
            )
            fastpath.reset_state(est, ip, fp, sample, home.q_h0)
            self._home_seen = 1.0
        self.status = StepStatus.OK

    def _refine_home(self, sample: TorsoSample) -> HomeFrame:
        """Average a sample into the home pose while the user has not moved since homing.

        The home frame is the torso pose at homing; while the user keeps standing still, later
        samples measure that same pose, so their mean estimates it better than the homing
        window alone (a homing error is an EE offset for the rest of the run). The first sample
        farther than the tolerances from the running mean ends the refinement for good. The EE
        reference (its pose in Σ_B at homing) is unchanged.
        """
        home = self.home
        assert home is not None
        cfg = self.config
        q = sample.q if float(sample.q @ self._home_sum_q) >= 0.0 else -sample.q
        turned = quat_angle(quat_multiply(q, quat_conjugate(home.q_h0)))
        if math.dist(
            sample.p, self._home_sum_p / self._home_n
        ) > cfg.home_refine_tolerance or turned > math.radians(cfg.home_refine_tolerance_deg):
            self._refining = False
            return home
        self._home_n += 1
        self._home_sum_p += sample.p
        self._home_sum_q += q
        q_mean = self._home_sum_q / np.linalg.norm(self._home_sum_q)
        self.home = HomeFrame(
            home.t0,
            self._home_sum_p / self._home_n,
            quat_to_matrix(q_mean).T,
            q_mean,
            home.p_e0_b,
            home.q_e0_b,
        )
        return self.home

    @property
    def raw_command(self) -> FloatArray:
        """The solver's output of the last step before the clamp (rad/s; a diagnostic)."""
        if self._fast is not None:
            return self._fast[5][22, : self.n]
        return self._raw

    def _compiled_step(self, sample: TorsoSample, q: FloatArray) -> FloatArray:
        """:meth:`step` on the compiled path (same maths, same status; see fastpath)."""
        p, qh, v, w = sample.p, sample.q, sample.v, sample.w
        if p.shape != (3,) or qh.shape != (4,) or q.shape != (self.n,):
            return self._halt(StepStatus.INVALID_INPUT)
        has_v, has_w = v is not None, w is not None
        if (has_v and v.shape != (3,)) or (has_w and w.shape != (3,)):
            return self._halt(StepStatus.INVALID_INPUT)
        ip, fp, home_arr, est, lim, work = self._fast  # type: ignore[misc]
        jac, p_raw, rot_raw = self.arm.frame_jacobian_raw(q, self._ws)
        bits = fastpath.control_step(
            ip,
            fp,
            home_arr,
            est,
            lim,
            self.limiter.activation,
            jac,
            p_raw,
            rot_raw,
            float(sample.t),
            p,
            qh,
            v if has_v else self._no_v,
            has_v,
            w if has_w else self._no_v,
            has_w,
            q,
            self._cmd,
            self._diag,
            work,
        )
        self.status = StepStatus.of(bits)
        self.sigma_min = float(self._diag[6])
        return (
            self._zero
            if bits & (StepStatus.INVALID_INPUT | StepStatus.REJECTED_JUMP)
            else self._cmd
        )

    def _halt(self, why: StepStatus) -> FloatArray:
        self.status = why
        return self._zero

    def _correction(self, state: TorsoState) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Δp_E (Σ_H,t0), R_B^{H,t0} and Δε (Σ_B) for the torso in ``state`` (Section IV-B).

        Under P1 (``rotation`` off) the torso orientation is taken as unchanged since t0, as the
        paper does: Δp_B = Δp_H and R_H,tk^{H,t0} = E.
        """
        home, mount, ws = self.home, self.mount, self._ws
        assert home is not None
        if not self.config.rotation:
            dp_b = delta_p_b(home, state.p, None, mount.p_hb)
            dp_e = delta_p_e(dp_b, delta_p_be(home, ws.p, mount.r_hb))
            d_eps = delta_q(home.q_e0_b, matrix_to_quat(ws.rot))[1:]
            return dp_e, mount.r_hb, d_eps
        r_h = quat_to_matrix(state.q)
        r_hk_h0 = home.r_i_h0 @ r_h
        dp_b = delta_p_b(home, state.p, r_h, mount.p_hb)
        dp_e = delta_p_e(dp_b, delta_p_be(home, ws.p, mount.r_hb, r_hk_h0))
        r_b_h0 = r_hk_h0 @ mount.r_hb
        dq = delta_q_home(home.q_e0_b, matrix_to_quat(ws.rot), self._q_hb, matrix_to_quat(r_hk_h0))
        return dp_e, r_b_h0, r_b_h0.T @ dq[1:]

    def step(self, sample: TorsoSample, q: FloatArray) -> FloatArray:
        """The joint velocity command (rad/s) for a new torso sample and joints at ``q`` (rad).

        Returns an internal buffer, valid until the next call (copy it to keep it).
        """
        home = self._home  # the compiled path refines its own copy; see the home property
        if home is None:
            return self._halt(StepStatus.NOT_HOMED)
        if self._fast is not None:
            return self._compiled_step(sample, np.asarray(q, dtype=np.float64))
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
        if self._refining:
            home = self._refine_home(sample)

        cfg, ws, task, mount = self.config, self._ws, self._task, self.mount
        now, nxt = self._now, self._next
        horizon = cfg.latency if cfg.predict else 0.0
        self.estimator.predict(horizon, now)
        if cfg.predict:
            # Feed-forward: the torso's mean velocity over the period the command is held.
            self.estimator.predict(horizon + cfg.dt, nxt)
            v_h = (nxt.p - now.p) / cfg.dt
            w_h = quat_log(quat_multiply(nxt.q, quat_conjugate(now.q))) / cfg.dt
        else:
            v_h, w_h = now.v, now.w
        self.arm.update(q, ws)
        dp_e, r_b_h0, d_eps = self._correction(now)
        self.dp_e[:] = dp_e
        self.d_eps[:] = d_eps
        task.jac = ws.jac
        task.d_eps = self.d_eps
        task.dp_e = r_b_h0.T @ dp_e
        v0 = v_b(home, v_h)  # torso velocity in Σ_H,t0
        if cfg.rotation:
            # J_B ẋ_B with the torso origin as the moving point: v_H + ω × (p_E − p_H).
            w0 = home.r_i_h0 @ w_h
            p_he = home.r_i_h0 @ quat_to_matrix(now.q) @ (mount.p_hb + mount.r_hb @ ws.p)
            twist = base_jacobian_twist(v0, w0, p_he)
            task.v_b = r_b_h0.T @ twist[:3]
            task.w_b = r_b_h0.T @ w0
        else:
            task.v_b = r_b_h0.T @ v0
            task.w_b = self._zero3
        task.q = q
        task.lower, task.upper = self.limiter.velocity_bounds(q)
        if self.solver.needs_target:
            target = nxt if cfg.predict else now
            dp_next, r_b_next, _ = self._correction(target)
            task.target_p = ws.p + r_b_next.T @ dp_next
            task.target_rot = r_b_next.T @ mount.r_hb @ quat_to_matrix(home.q_e0_b)
        qdot = self.solver.solve(task)
        self._raw = qdot
        if qdot.shape != (self.n,) or not np.all(np.isfinite(qdot)):
            return self._halt(StepStatus.INVALID_INPUT)
        active_lo = qdot <= task.lower + 1e-9
        active_hi = qdot >= task.upper - 1e-9
        speed_bound = (active_lo & (task.lower <= -self.limits.velocity)) | (
            active_hi & (task.upper >= self.limits.velocity)
        )
        position_bound = (active_lo | active_hi) & ~speed_bound
        self._cmd[:] = self.limiter.apply(q, qdot)

        status = StepStatus.OK
        self.sigma_min = float(np.linalg.svd(ws.jac[:3], compute_uv=False)[-1])
        if self.sigma_min < cfg.singularity_threshold:
            status |= StepStatus.NEAR_SINGULARITY
        flags = self.limiter.flags
        if flags & LimitFlags.VELOCITY or np.any(speed_bound):
            status |= StepStatus.VELOCITY_LIMITED
        if flags & LimitFlags.POSITION or np.any(position_bound):
            status |= StepStatus.AT_JOINT_LIMIT
        if flags & LimitFlags.FROZEN:
            status |= StepStatus.JOINT_FROZEN
        self.status = status
        return self._cmd

"""The compensation controller: one object used by the simulator, replay and the live loop.

``reset(sample, q)`` records the local home frame Σ_H,t0 and the EE pose; each
``step(sample, q)`` turns a new torso sample and the measured joint positions into a joint
velocity command (rad/s) held for one control period: the pipeline of
:mod:`sracomp.compensation.step` — sample checks and the torso estimate (predicted past the
sensor latency with ``predict``), frame transformation (Section IV-B; the full floating-base
model with ``rotation``, else the paper's P1), the solver (NBM or RJM, Section III-C, with the
configured pseudo-inverse, Section IV-C; or the strict hierarchical QP, or Pink), joint
clamping (Section IV-D). The maths lives once, in those kernels.

Bad input never moves the arm: a step without a home frame, with a non-finite or malformed
sample or joint vector, with a time stamp that does not advance, or with a torso sample outside
the plausibility envelope commands a controlled stop (zero velocity at once, or decelerating at
the acceleration limits when they are on: :meth:`CompensationController.brake`) and says why
in :attr:`CompensationController.status`.
"""

from __future__ import annotations

import numpy as np

from sracomp.body.keep_clear import KeepClear
from sracomp.body.measured import MEASURED_PARTS
from sracomp.compensation import state
from sracomp.compensation import step as kernels
from sracomp.compensation.body_step import (
    BODY_NEEDS_HOME,
    BODY_PENDING,
    forget_body_entry,
    measure_body_entry,
    reset_body_entry,
    set_body_state,
    settle_body_entry,
)
from sracomp.compensation.codes import REFUSED_INPUT, SOLVERS, StepStatus
from sracomp.compensation.estimation import estimator_reset
from sracomp.compensation.frames import HomeFrame, set_geometry, set_home
from sracomp.compensation.keep_clear import set_guard
from sracomp.compensation.limits import joint_margin, stop_periods, watchdog_stop_start
from sracomp.compensation.options import INPUT_TIMEOUT, ControllerConfig, Gain
from sracomp.compensation.solvers import rjm_rows
from sracomp.errors import TrajectoryError
from sracomp.kinematics.arm import ArmModel, JointLimits
from sracomp.kinematics.mount import Mount
from sracomp.motion.trajectory import BODY_SEGMENTS, TorsoSample
from sracomp.spatial import FloatArray, as_f8

# the public names of the controller's interface, declared in codes and options
__all__ = ["INPUT_TIMEOUT", "REFUSED_INPUT", "SOLVERS", "CompensationController",
           "ControllerConfig", "Gain", "StepStatus", "make_solver"]  # fmt: skip

def make_solver(config: ControllerConfig, arm: ArmModel, limits: JointLimits) -> object | None:
    """The Python solver of ``config.solver`` when it is solved outside the kernels (HQP,
    Pink), else None (none, NBM and RJM run inside the step)."""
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
            config.pink_gain,
        )
    return None


#: Gain of the return's joint-space law θ̇ = k_r (θ* − θ) (1/s, :meth:`CompensationController.
#: move_toward`): at 0.3 rad/s it slows within 0.15 rad of the working posture, decelerating
#: at k_r·θ̇ = 0.6 rad/s² at most.
RETURN_GAIN = 2.0


class CompensationController:
    """Keeps the EE still while the torso moves (NBM / RJM / HQP / Pink, SVF, joint limits).

    Args:
        arm: the arm model (Jacobian in Σ_B).
        mount: torso → base transform (P2).
        config: controller parameters.
        limits: joint limits to enforce (default: the arm's own).
        body: with ``config.keep_clear``, the wearer's body capsules and the arm's links to
            keep clear of it (default: the standard 1.75 m wearer's head sweep, neck, trunk
            and shoulder support, :meth:`~sracomp.body.keep_clear.KeepClear.standard`).
    """

    def __init__(
        self,
        arm: ArmModel,
        mount: Mount,
        config: ControllerConfig | None = None,
        limits: JointLimits | None = None,
        body: KeepClear | None = None,
    ) -> None:
        self.arm = arm
        self.mount = mount
        self.config = config or ControllerConfig()
        self.limits = limits or arm.limits
        n = arm.n
        self.solver = make_solver(self.config, arm, self.limits)
        needs_target = bool(getattr(self.solver, "needs_target", False))
        self._params = state.params_of(self.config, arm.base_is_root, needs_target)
        release = "x" if self.config.rjm_release == "auto" else self.config.rjm_release
        self._rows = rjm_rows(release)
        self._geometry = state.geometry()
        set_geometry(
            self._geometry[0], mount.r_hb, mount.p_hb, arm.base_rotation_in_root(),
            arm.base_position_in_root(),
        )  # fmt: skip
        self._state = state.ctrl_state(n)
        self._state[0].rows[:] = self._rows
        self._estimator = state.estimator_state()
        acc = np.full(n, np.inf)
        if self.config.acceleration_limits:
            acc = self.limits.acceleration
            if self.config.max_acceleration > 0.0:
                acc = np.full(n, self.config.max_acceleration)
        self._lim = np.vstack((self.limits.lower, self.limits.upper, self.limits.velocity, acc))
        if hasattr(self.solver, "follow_speed_limits"):  # a QP solver of its own limits
            self.solver.follow_speed_limits(self._lim[2])
        self._task = state.task(n, self.config.dt)
        self._work = state.work(n)
        self._guard = state.guard(n)
        #: The body and links the controller keeps clear of (None without keep_clear).
        self.body = None
        # the wearer's measured segments: their envelope, velocity history and pending parts
        self._body = state.body_state()
        self._body_view = state.kernel_view(self._body)
        self._measured_on = False  # measured parts may be in the guard's slots
        self._no_q = np.array([1.0, 0.0, 0.0, 0.0])
        if self.config.keep_clear:
            self.body = body or KeepClear.standard(arm, mount, self.config.body_safety_distance)
            set_guard(self._guard[0], arm, mount, self.body)
            set_body_state(self._body, arm, mount, self.body, self.config.max_body_speed)
        # the kernels take plain ndarray views of the records (see state.kernel_view)
        self._kernel_args = tuple(
            state.kernel_view(a)
            for a in (self._params, self._geometry, self._state, self._estimator, self._task,
                      self._work, self._guard)
        )  # fmt: skip
        self._ws = arm.workspace()
        self._cmd = np.zeros(n)
        self._no_v = np.zeros(3)
        self._home: HomeFrame | None = None
        self._home_seen = 1.0
        self.status = StepStatus.NOT_HOMED
        #: Δp_E in Σ_H,t0 (m) of the last step (home minus current).
        self.dp_e = self._state[0].dp_e
        #: Δε of the last step (vector part of ΔQ, Σ_B).
        self.d_eps = self._state[0].d_eps

    @property
    def home(self) -> HomeFrame | None:
        """The home frame Σ_H,t0 (refined while the user still stands still, if configured)."""
        h = self._home
        if h is not None and self._state[0].hn != self._home_seen:  # refined since
            self._home_seen = float(self._state[0].hn)
            g = self._geometry[0]
            h = HomeFrame(h.t0, g.p_h0.copy(), g.r_i_h0.copy(), g.q_h0.copy(), h.p_e0_b, h.q_e0_b)
            self._home = h
        return h

    @home.setter
    def home(self, value: HomeFrame | None) -> None:
        """Set (or clear, with None) the home frame the step holds the EE at."""
        self._home = value
        if value is not None:
            set_home(self._geometry[0], value)
            self._home_seen = float(self._state[0].hn)

    def __repr__(self) -> str:
        return (
            f"CompensationController(arm={self.arm!r}, solver={self.config.solver!r}, "
            f"estimator={self.config.estimator!r})"
        )

    @property
    def n(self) -> int:
        """Number of controlled joints."""
        return self.arm.n

    @property
    def sigma_min(self) -> float:
        """Smallest singular value of J_Mv at the last step (m/rad)."""
        return float(self._state[0].sigma_min)

    @property
    def clearance(self) -> tuple[float, str, str] | None:
        """With ``keep_clear``: the last step's smallest distance (m) of a moved link from the
        body, that link's name and the body capsule's; None without it (or before a step)."""
        gd = self._guard[0]
        if self.body is None or not np.isfinite(gd.d_min):
            return None
        k = int(gd.body_min)
        name = (self.body.body[k].name if k < len(self.body.body)
                else MEASURED_PARTS[k - len(self.body.body)][0])  # fmt: skip
        return float(gd.d_min), self.body.links[int(gd.link_min)].name, name

    def _follow_body(self, sample: TorsoSample, arrival: float | None) -> StepStatus | None:
        """keep_clear: the sample's measured body parts into the guard (:meth:`_measure_body`),
        or, for a sample without them after samples with them, the standard body's guesses
        back (a source that stops measuring a part leaves no stale part behind). Returns the
        refusal, if any: segments of the wrong shape (``INVALID_INPUT``), or outside their
        envelope (:mod:`sracomp.body.plausible`; ``REJECTED_JUMP``, in the same run of
        rejections as the torso's, latching ``REHOME_REQUIRED`` as it does)."""
        seg, head_q = sample.segments, sample.head_q
        if seg is None:
            if self._measured_on:
                forget_body_entry(self._body_view, self._kernel_args[6])
                self._measured_on = False
            return None
        if np.shape(seg) != (len(BODY_SEGMENTS), 3) or (head_q is not None
                                                        and np.shape(head_q) != (4,)):
            return StepStatus.INVALID_INPUT
        return self._measure_body(sample, float(sample.t) if arrival is None else float(arrival))

    def _measure_body(self, sample: TorsoSample, arrival: float) -> StepStatus | None:
        """keep_clear with a sample that measures the wearer's segments: judged by the body's
        envelope first; then their parts into the guard in the URDF root frame, in place of
        the standard body's guesses, with their ends' velocities
        (:func:`~sracomp.compensation.body_step.measure_body`). The guard as it was is kept
        until the step accepts the sample (:meth:`_settle_body`): a sample the step refuses is
        never followed."""
        head_q = sample.head_q
        _, _, cs, _, _, _, gd = self._kernel_args
        outcome = measure_body_entry(
            self._body_view, gd, cs, as_f8(sample.p), as_f8(sample.q), as_f8(sample.segments),
            self._no_q if head_q is None else as_f8(head_q), head_q is not None,
            float(sample.t), arrival,
        )  # fmt: skip
        if outcome == BODY_PENDING:
            self._measured_on = True
            return None
        if outcome == BODY_NEEDS_HOME:
            return StepStatus.REHOME_REQUIRED
        return StepStatus.of(kernels.refused_entry(self._kernel_args[0], cs, arrival))

    def _settle_body(self) -> None:
        """After the step: a sample it followed adds its parts to the velocity history and its
        segments to the envelope's reference; one it refused leaves the guard as it was."""
        settle_body_entry(self._body_view, self._kernel_args[6],
                          bool(self.status & REFUSED_INPUT))  # fmt: skip

    @property
    def raw_command(self) -> FloatArray:
        """The solver's output of the last step before the clamp (rad/s; a diagnostic)."""
        return self._state[0].raw

    def warm_up(self, q: FloatArray, stage: str = "step") -> None:
        """Run one homing and two steps on a synthetic still torso at joints ``q``, then forget
        them (no home frame): the compiled kernels are loaded (or compiled, once per
        installation) before the first real step, so that step takes no longer than the others.

        ``stage``: ``"step"`` (the whole step), or only its kernels for stages 1–2
        (``"prepare"``, :func:`~sracomp.compensation.step.prepare_entry`) or 3–4 (``"solve"``,
        :func:`~sracomp.compensation.step.solve_finish_entry`): compiled in two processes at
        once, they are cached, and ``"step"`` then links them instead of compiling them.
        """
        if stage not in ("step", "prepare", "solve"):
            raise ValueError(f"unknown warm-up stage {stage!r}")
        still = TorsoSample(0.0, np.array([0.0, 0.0, 1.3]), np.array([1.0, 0.0, 0.0, 0.0]))
        q = np.array(q, dtype=np.float64)
        self.reset(still, q)
        for k in (1, 2):
            sample = TorsoSample(k * self.config.dt, still.p.copy(), still.q.copy())
            if stage == "step":
                if k == 2 and self.body is not None:  # the measured segments' kernels too
                    sample.segments = np.full((len(BODY_SEGMENTS), 3), np.nan)
                    sample.head_q = still.q.copy()
                self.step(sample, q)
                continue
            args = self.kernel_args(sample, q)
            assert args is not None  # a still torso at valid joints
            pr, _, cs, _, task, wk, gd = self._kernel_args
            if stage == "prepare":
                kernels.prepare_entry(*args, task, wk)
            else:  # the built-in solvers' path, and an outside solver's finish
                kernels.solve_finish_entry(pr, cs, gd, task, self._lim, self._cmd, wk)
                qdot = np.zeros(self.n)
                kernels.finish_entry(pr, cs, gd, task, self._lim, qdot, self._cmd, wk)
        if stage == "step" and self.body is not None:  # the wearer's segments' refusal too
            kernels.refused_entry(self._kernel_args[0], self._kernel_args[2], 3 * self.config.dt)
            forget_body_entry(self._body_view, self._kernel_args[6])
            self._measured_on = False
        self._home = None
        self.status = StepStatus.NOT_HOMED

    def reset(
        self,
        sample: TorsoSample,
        q: FloatArray,
        arrival: float | None = None,
        *,
        last: TorsoSample | None = None,
    ) -> None:
        """Record the home frame Σ_H,t0 from ``sample`` and the EE pose at joint positions ``q``
        (rad). ``arrival`` (s, the caller's clock; default the sample's time stamp) is when the
        newest sample arrived: the plausibility gate counts from it (see :meth:`step`).

        ``last``: the newest sample actually received, when ``sample`` is an average of a
        still window (:meth:`~sracomp.motion.stillness.StillnessDetector.home_sample`): the
        gate judges the next sample against it, the last accepted one, not against the
        average (default: ``sample`` itself).

        Raises:
            TrajectoryError: if a sample or the joint vector is not valid (homing on bad data
                would make every later command wrong).
        """
        q = np.asarray(q, dtype=np.float64)
        last = sample if last is None else last
        if not (sample.is_valid() and last.is_valid()):
            raise TrajectoryError("cannot record the home frame from an invalid torso sample")
        if q.shape != (self.n,) or not np.all(np.isfinite(q)):
            raise TrajectoryError(f"cannot home: joint vector must be {self.n} finite values")
        self.arm.update(q, self._ws)
        home = HomeFrame.capture(sample.t, sample.p, sample.q, self._ws.p, self._ws.rot)
        cs, pr = self._state[0], self._params[0]
        cs.t_last = last.t
        cs.a_last = last.t if arrival is None else float(arrival)
        cs.p_last[:] = last.p
        cs.q_last[:] = last.q
        cs.rej_since, cs.need_home = -1.0, 0.0
        cs.refining = float(pr.refine)
        cs.hn = 1.0
        cs.hsp[:] = sample.p
        cs.hsq[:] = home.q_h0
        cs.activation[:] = 1.0
        cs.rows[:] = self._rows
        cs.chosen = 0
        cs.dp_e[:] = 0.0
        cs.d_eps[:] = 0.0
        cs.prev[:] = 0.0  # the arm is at rest when it homes
        cs.sat_left = 0.0
        kernels.vel_ring_home_entry(self._kernel_args[2], *self._sample_parts(last))
        self.home = home
        estimator_reset(pr.estimator, pr, self._estimator[0], *self._sample_parts(sample))
        self._task[0].q_ref[:] = q
        reset_body_entry(self._body_view)
        if self.solver is not None:
            self.solver.reset()
        self.status = StepStatus.OK

    def _sample_parts(self, sample: TorsoSample) -> tuple:
        v, w = sample.v, sample.w
        return (
            float(sample.t), as_f8(sample.p), as_f8(sample.q),
            self._no_v if v is None else as_f8(v), v is not None,
            self._no_v if w is None else as_f8(w), w is not None,
        )  # fmt: skip

    def _halt(self, why: StepStatus) -> FloatArray:
        self.status = why
        return self.brake()

    def brake(self) -> FloatArray:
        """The next command of a controlled stop (rad/s): the command in force brought towards
        zero at the acceleration limits (zero at once without them); it becomes the command
        in force. What every refused input gets, and what a caller that stops commanding (a
        watchdog) should send. Returns an internal buffer, valid until the next call."""
        kernels.halt_entry(self._kernel_args[0], self._kernel_args[2], self._lim, self._cmd)
        return self._cmd

    def cap_speed(self, cap: float | None) -> None:
        """Cap every joint's speed at ``cap`` (rad/s) on top of its own limit (None: the arm's
        own limits again): the rejoin after a fault (:class:`~sracomp.compensation.recovery.
        Recovery`). The clamp (step 1 of :mod:`~sracomp.compensation.limits`) applies it."""
        v = self.limits.velocity
        self._lim[2] = v if cap is None else np.minimum(v, max(float(cap), 0.0))

    @property
    def last_accepted(self) -> tuple[float, float]:
        """The last accepted sample's time stamp and arrival (s): what the step judges the
        next sample's against."""
        cs = self._state[0]
        return float(cs.t_last), float(cs.a_last)

    @property
    def command_in_force(self) -> FloatArray:
        """The last command sent (rad/s): what the acceleration bound and a stop start from."""
        return self._state[0].prev

    @property
    def speed_limits(self) -> FloatArray:
        """The joint speed limits in force (rad/s): the arm's own, or capped."""
        return self._lim[2]

    def posture_quality(self, q: FloatArray) -> tuple[float, float]:
        """The smallest joint margin (rad, to the limits in force) and σ_min(J_v) (m/rad) of
        the arm at ``q`` — what :func:`~sracomp.compensation.recovery.posture_worse` compares
        with the working posture's."""
        q = np.asarray(q, dtype=np.float64)
        margin = joint_margin(q, self.limits.lower, self.limits.upper)
        sigma = float(np.linalg.svd(self.arm.jacobian(q)[:3], compute_uv=False)[-1])
        return margin, sigma

    def move_toward(self, q: FloatArray, target: FloatArray, speed: float) -> FloatArray:
        """One period of a slow joint move from ``q`` to ``target`` (rad): θ̇ = clip(k_r (θ* −
        θ), ±min(speed, θ̇_max)) with k_r = RETURN_GAIN (1/s), kept within θ̇_prev ± aΔt of
        the command in force and within the position limits; it becomes the command in force
        (a stop from it brakes as from any command). The return to the working posture before
        a re-home (:mod:`~sracomp.compensation.recovery`). Returns an internal buffer."""
        dt, prev = self.config.dt, self._state[0].prev
        cap = np.minimum(self._lim[2], speed)
        v = np.clip(RETURN_GAIN * (np.asarray(target) - np.asarray(q)), -cap, cap)
        step = np.where(np.isfinite(self._lim[3]), self._lim[3] * dt, np.inf)
        v = np.clip(v, prev - step, prev + step)
        v = np.clip(v, (self.limits.lower - q) / dt, (self.limits.upper - q) / dt)
        if not np.all(np.isfinite(v)):
            return self.brake()
        prev[:] = v
        self._cmd[:] = v
        return self._cmd

    def brake_after(self, timeout: float) -> float:
        """How long (s) after the last valid sample a watchdog with ``timeout`` (s) starts the
        controlled stop so that its zero command comes by the timeout: ``timeout − (n − 1) Δt``
        for the ``n`` braking periods the command in force needs (:func:`~sracomp.compensation.
        limits.stop_periods`; a slow command: the timeout itself), but never before half the
        timeout — a late sample or two must not stop the arm. From a speed needing more than
        that (v > a·(timeout/2 + Δt)), the zero comes ``(n − 1) Δt`` after half the timeout."""
        dt = self.config.dt
        return watchdog_stop_start(stop_periods(self._lim, self._state[0].prev, dt), dt, timeout)

    def kernel_args(
        self, sample: TorsoSample, q: FloatArray, arrival: float | None = None
    ) -> tuple | None:
        """The step kernels' arguments for ``sample`` at joints ``q`` (rad) up to the task
        record (see :func:`~sracomp.compensation.step.control_step_entry`; the rest are
        :meth:`kernel_outputs`), or None if the sample's or the joints' shapes are wrong.
        For :meth:`step` and for tools that ask numba about the kernels (``sracomp warm``)."""
        # contiguous float64 (a copy only of a strided view, e.g. a row of a trajectory's
        # quaternion columns): the kernels are compiled, and cached, for one array layout
        q = as_f8(q)
        p = as_f8(sample.p)
        qh = as_f8(sample.q)
        v, w = sample.v, sample.w
        if p.shape != (3,) or qh.shape != (4,) or q.shape != (self.n,):
            return None
        if (v is not None and np.shape(v) != (3,)) or (w is not None and np.shape(w) != (3,)):
            return None
        pr, g, cs, st, _, _, gd = self._kernel_args
        jac, p_raw, rot_raw = self.arm.frame_jacobian_raw(q, self._ws)
        return (
            pr, g, cs, st, gd, self._lim, jac, p_raw, rot_raw,
            float(sample.t), float(sample.t) if arrival is None else float(arrival), p, qh,
            self._no_v if v is None else as_f8(v), v is not None,
            self._no_v if w is None else as_f8(w), w is not None,
            q,
        )  # fmt: skip

    def kernel_outputs(self) -> tuple:
        """The step kernel's last arguments: the task record, the command buffer and the work
        record (see :meth:`kernel_args`)."""
        return self._kernel_args[4], self._cmd, self._kernel_args[5]

    def step(self, sample: TorsoSample, q: FloatArray, arrival: float | None = None) -> FloatArray:
        """The joint velocity command (rad/s) for a new torso sample and joints at ``q`` (rad).

        ``arrival`` (s, the same clock as :meth:`reset`'s; default the sample's time stamp) is
        when the sample arrived. The sample is judged against a fixed envelope around the last
        accepted one, counted in arrival time: farther than ``max_torso_speed`` and
        ``max_torso_rate`` allow (over at most ``plausibility_horizon``) → a controlled stop
        (:meth:`brake`), ``REJECTED_JUMP``; rejections never widen the envelope, and a run of
        them lasting ``plausibility_horizon`` latches ``REHOME_REQUIRED`` (stopped until
        :meth:`reset`). With ``keep_clear``, the wearer's segments the sample carries are judged
        first, against their own fixed envelope (:mod:`sracomp.body.plausible`), in the same
        run of rejections, and enter the dampers only if the step accepts the sample.

        Returns an internal buffer, valid until the next call (copy it to keep it).
        """
        if self._home is None:
            return self._halt(StepStatus.NOT_HOMED)
        if self.body is None:
            return self._step(sample, q, arrival)
        refused = self._follow_body(sample, arrival)
        if refused is not None:
            return self._halt(refused)
        cmd = self._step(sample, q, arrival)
        self._settle_body()
        return cmd

    def _step(self, sample: TorsoSample, q: FloatArray, arrival: float | None) -> FloatArray:
        """:meth:`step` once the body (with keep_clear) is in the guard."""
        args = self.kernel_args(sample, q, arrival)
        if args is None:
            return self._halt(StepStatus.INVALID_INPUT)
        pr, _, cs, _, task, wk, gd = self._kernel_args
        if self.solver is None:
            bits = kernels.control_step_entry(*args, task, self._cmd, wk)
        else:
            bits = kernels.prepare_entry(*args, task, wk)
            if bits != 0:
                return self._halt(StepStatus.of(bits))
            solve = self.solver.solve  # type: ignore[attr-defined]
            qdot = np.asarray(solve(self._task[0]), dtype=np.float64)
            if qdot.shape != (self.n,):
                return self._halt(StepStatus.INVALID_INPUT)
            bits = kernels.finish_entry(pr, cs, gd, task, self._lim, qdot, self._cmd, wk)
        self.status = StepStatus.of(bits)
        return self._cmd

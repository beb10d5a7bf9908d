"""Physics simulation in MuJoCo: the wearer's torso drives the base, the arm has dynamics.

The same controller object and sensor model as the kinematic simulator; what changes is the
arm. Each joint is driven the way a real arm's joint *velocity* mode works: the firmware
integrates the commanded velocity into a position set-point (kept within the joint limits) and
closes a stiff position loop with velocity feed-forward, on top of gravity compensation, and it
never asks the joint for more than its speed limit:

    q̇_ref → q̇_cmd (at most a_max Δt per step),   q_ref ← q_ref + q̇_ref Δt,
    v_d = clip(q̇_ref + ω_p (q_ref − q), ±q̇_lim),   τ = I ω_v (v_d − q̇),

clipped with the gravity compensation to the URDF's effort limits. A pure velocity servo
(τ = K (q̇_cmd − q̇)) would let the arm sag under gravity and drift; the position loop on the
integrated command is what makes a velocity-commanded arm hold its pose, so that is the model.
A soft velocity loop lets the inertial coupling between joints push a joint past its speed
limit when a neighbour reverses (which the paper's methods do every step under sensor noise at
their 0.1 rad/s limit); the actual joint speeds are logged so that this stays visible. The
−I ω_v q̇ term is an actuator bias MuJoCo integrates implicitly, which keeps a stiff loop
stable at a 1 kHz step.
The gains are set per joint from the arm's inertia I at q0 (armature included) for stated
bandwidths ω_p, ω_v (:data:`SERVOS`): ``stiff`` (position 40 Hz, velocity 200 Hz) behaves
almost like the kinematic simulator, ``realistic`` (8 Hz, 40 Hz) like a lightweight arm's joint
drive. The torso is a free body put on the *true* torso trajectory at every physics step:
its pose and velocity are set and its acceleration over the step imposed
(:meth:`MujocoWorld.set_torso`), so the arm feels the inertial forces of the moving base
(a mocap body would only re-pose it); the EE marker site is the optical tracker.

Physics runs at ``physics_rate`` (default 1 kHz, rounded to a whole number of steps per
control period: 17 steps of 0.98 ms at 60 Hz); the controller runs at the sensor rate with the
same sensor model as the kinematic simulator.

MuJoCo is imported here only (``pip install mujoco``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sracomp.body.measured import MEASURED_PARTS, measured_capsules, replaced_parts
from sracomp.compensation.controller import CompensationController
from sracomp.errors import SracompError
from sracomp.motion.sensor import Sampler
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.sim.kinematic import SimulationResult
from sracomp.sim.loop import control_loop, sense
from sracomp.sim.mujoco_model import JointDynamics, MeasuredGeom, build_mjcf
from sracomp.spatial import FloatArray, matrix_to_quat, quat_to_matrix


@dataclass(frozen=True)
class Servo:
    """Joint servo of the velocity mode.

    A cascade, as in a servo drive: an outer position loop of bandwidth ``position_hz`` turns
    the position error into a velocity set-point, an inner velocity loop of bandwidth
    ``velocity_hz`` turns the velocity error into torque.

    Attributes:
        name: label.
        position_hz: bandwidth of the position loop (Hz).
        velocity_hz: bandwidth of the velocity loop (Hz), several times ``position_hz``.
        accel_limit: the firmware's acceleration limit on the velocity set-point (rad/s²):
            None (default) ramps each command change at the arm's own joint acceleration
            limits, as a drive's set-point limiter does (libfranka's ``franka::limitRate``;
            the joint acceleration parameters of ``Limitation`` in Kinova's Jaco API): the
            60 Hz command is a step every period, which no drive applies as a step; ``inf``
            follows every command step at once.
        feedforward: add the torque the velocity set-point's change needs through the arm's
            joint-space inertia, M(q) v̇_d with v̇_d = (v_d − v_d⁻)/Δt (computed-torque
            feed-forward, Siciliano et al., *Robotics: Modelling, Planning and Control*, 2009,
            §8.5.2, as a model-based drive does), so that one joint's change does not push
            its neighbours. It is the *clipped* set-point's rate: a joint held at its speed
            limit gets no feed-forward, however the ramp behind it moves. Off in ``stiff``
            and ``realistic`` (decentralised drives), on in ``model``.
    """

    name: str
    position_hz: float
    velocity_hz: float
    accel_limit: float | None = None
    feedforward: bool = False


SERVOS = {
    "stiff": Servo("stiff", 40.0, 200.0),
    "realistic": Servo("realistic", 8.0, 40.0),
    "model": Servo("model", 8.0, 40.0, feedforward=True),
}
ENGINES = ("kinematic", "mujoco")


def import_mujoco() -> Any:
    """Import MuJoCo, choosing headless EGL rendering when there is no display.

    MuJoCo picks its OpenGL backend at import, from ``MUJOCO_GL``; an explicit setting wins.
    """
    import os

    if "MUJOCO_GL" not in os.environ and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        os.environ["MUJOCO_GL"] = "egl"
    return _mujoco()


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:
        raise SracompError(
            f"--engine mujoco needs the mujoco package ({exc}); pip install mujoco"
        ) from None
    return mujoco


def full_inertia(mujoco: Any, model: Any, data: Any, out: FloatArray) -> None:
    """The dense joint-space inertia M(q) (armature included) into ``out`` (nv × nv)."""
    try:  # MuJoCo >= 3.3: (model, data, dst); before: (model, dst, qM)
        mujoco.mj_fullM(model, data, out)
    except TypeError:
        mujoco.mj_fullM(model, out, data.qM)


class MujocoWorld:
    """The MuJoCo model and data of the wearer and the arm, with the joint servo."""

    def __init__(
        self,
        controller: CompensationController,
        home_p: FloatArray,
        home_q: FloatArray,
        q0: FloatArray,
        *,
        timestep: float = 0.001,
        servo: Servo = SERVOS["realistic"],
        joint_dynamics: JointDynamics | None = None,
        contacts: bool = True,
        body: MeasuredBody | None = None,
    ) -> None:
        mujoco = import_mujoco()
        self.mj = mujoco
        arm = controller.arm
        self.xml = build_mjcf(arm, controller.mount, home_p, home_q, timestep=timestep,
                              joint_dynamics=joint_dynamics, contacts=contacts,
                              measured=body.geoms if body else None,
                              replaced=body.replaced if body else frozenset())  # fmt: skip
        try:
            self.model = mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as exc:
            raise SracompError(f"MuJoCo cannot build the model of {arm.name}: {exc}") from None
        self.data = mujoco.MjData(self.model)
        self.servo = servo
        names = arm.joint_names
        self.qpos_adr = np.array([self.model.joint(j).qposadr[0] for j in names])
        self.dof_adr = np.array([self.model.joint(j).dofadr[0] for j in names])
        self.site = self.model.site("ee_marker").id
        torso = self.model.joint("torso_free")
        self.torso_qpos = int(torso.qposadr[0])
        self.torso_dof = int(torso.dofadr[0])
        self.torso_armature = self.model.dof_armature[self.torso_dof : self.torso_dof + 6].copy()
        self.actuators = np.array([self.model.actuator(f"{j}_motor").id for j in names])
        self.body = body
        geoms = body.geoms if body else []
        self.mocap = np.array([self.model.body(g.body_name).mocapid[0] for g in geoms],
                              dtype=int)  # fmt: skip
        self.dt = float(self.model.opt.timestep)
        self.reset(q0)
        self._mass = np.zeros((self.model.nv, self.model.nv))  # M(q), refilled by feed-forward
        self._arm_block = np.ix_(self.dof_adr, self.dof_adr)
        # Gains from the joint-space inertia at q0 (armature included): K_p = I ω², K_d = 2ζIω.
        full_inertia(mujoco, self.model, self.data, self._mass)
        inertia = np.diag(self._mass)[self.dof_adr]
        self.omega_p = 2.0 * math.pi * servo.position_hz
        self.kd = inertia * 2.0 * math.pi * servo.velocity_hz  # velocity-loop gain (N·m·s/rad)
        self.kp = self.kd * self.omega_p  # equivalent position stiffness (N·m/rad)
        self.model.actuator_biasprm[self.actuators, 1] = 0.0
        self.model.actuator_biasprm[self.actuators, 2] = -self.kd
        limits = controller.limits
        self.q_lo, self.q_hi, self.v_lim = limits.lower, limits.upper, limits.velocity
        self.accel = (
            np.asarray(limits.acceleration, dtype=np.float64)
            if servo.accel_limit is None
            else np.full(arm.n, float(servo.accel_limit))
        )

    def reset(self, q0: FloatArray) -> None:
        """Joints at ``q0`` at rest, set-point ``q0`` (the measured parts where they start)."""
        d = self.data
        if self.body is not None:
            self.set_body(0)
        d.qpos[self.qpos_adr] = q0
        d.qvel[:] = 0.0
        self.q_ref = np.array(q0, dtype=np.float64)
        self.qdot_ref = np.zeros_like(self.q_ref)
        self._v_d = np.zeros_like(self.q_ref)
        self.mj.mj_forward(self.model, d)

    def set_torso(
        self,
        p: FloatArray,
        q: FloatArray,
        v: FloatArray | None = None,
        w: FloatArray | None = None,
        acc: FloatArray | None = None,
        ang_acc: FloatArray | None = None,
    ) -> None:
        """Put the torso on its path for the next physics step: pose (m; quaternion w, x, y,
        z), velocity ``v`` and angular velocity ``w`` (m/s, rad/s, Σ_I) and the accelerations
        ``acc``, ``ang_acc`` (m/s², rad/s², Σ_I) it has over the step (zero where None).

        MuJoCo's free joint holds the angular velocity in the body frame, hence R_IHᵀ ω; its
        derivative there is R_IHᵀ ω̇ (the ω × ω term vanishes). The acceleration is imposed
        through the torso's armature (:data:`~sracomp.sim.mujoco_model.TORSO_ARMATURE`)."""
        d, a, k = self.data, self.torso_qpos, self.torso_dof
        d.qpos[a : a + 3] = p
        d.qpos[a + 3 : a + 7] = q
        r_t = quat_to_matrix(q).T
        zero = np.zeros(3)
        d.qvel[k : k + 3] = zero if v is None else v
        d.qvel[k + 3 : k + 6] = zero if w is None else r_t @ w
        d.qfrc_applied[k : k + 3] = self.torso_armature[:3] * (zero if acc is None else acc)
        d.qfrc_applied[k + 3 : k + 6] = self.torso_armature[3:] * (
            zero if ang_acc is None else r_t @ ang_acc
        )

    def set_body(self, i: int) -> None:
        """The measured parts where the take has them at physics step ``i``."""
        body = self.body
        if body is not None:
            self.data.mocap_pos[self.mocap] = body.pos[i]
            self.data.mocap_quat[self.mocap] = body.quat[i]

    @property
    def q(self) -> FloatArray:
        """Joint positions (rad), the arm's encoders."""
        return self.data.qpos[self.qpos_adr].copy()

    @property
    def qdot(self) -> FloatArray:
        """Joint velocities (rad/s)."""
        return self.data.qvel[self.dof_adr].copy()

    def step(self, qdot_cmd: FloatArray) -> None:
        """One physics step with the velocity command ``qdot_cmd`` (rad/s) held."""
        step = self.accel * self.dt
        self.qdot_ref += np.clip(qdot_cmd - self.qdot_ref, -step, step)
        self.q_ref = np.clip(self.q_ref + self.qdot_ref * self.dt, self.q_lo, self.q_hi)
        q = self.data.qpos[self.qpos_adr]
        v_d = np.clip(self.qdot_ref + self.omega_p * (self.q_ref - q), -self.v_lim, self.v_lim)
        # actuator force = ctrl − K_d q̇ = K_d (v_d − q̇), clamped to the effort limit
        ctrl = self.kd * v_d
        if self.servo.feedforward:  # M(q) at the current state (mj_step's last mj_forward)
            full_inertia(self.mj, self.model, self.data, self._mass)
            ctrl += self._mass[self._arm_block] @ ((v_d - self._v_d) / self.dt)
        self._v_d = v_d
        self.data.ctrl[self.actuators] = ctrl
        self.mj.mj_step(self.model, self.data)

    def ee(self) -> tuple[FloatArray, FloatArray]:
        """World position (m) and orientation (w, x, y, z) of the EE marker."""
        d = self.data
        return d.site_xpos[self.site].copy(), matrix_to_quat(d.site_xmat[self.site].reshape(3, 3))


@dataclass
class VideoOptions:
    """What to render: the file (``.mp4``, or ``.gif`` where no encoder is found), size, rate."""

    path: str
    width: int = 400  # per view; the frame holds two side by side
    height: int = 320  # a multiple of 16, as video encoders want
    fps: float = 25.0
    trail_every: float = 0.05  # s between trail points of the EE path
    still_at: float | None = None  # also save the frame at this time (s) as <path>.png
    messages: list[str] = field(default_factory=list)


def _log_arrays(rows: int, n: int) -> dict[str, FloatArray]:
    """The logged rows' arrays: joints (rad), commands and actual speeds (rad/s), the EE in
    Σ_I and Σ_B (m; w, x, y, z)."""
    return {
        "q": np.empty((rows, n)),
        "qdot": np.zeros((rows, n)),
        "qvel": np.empty((rows, n)),
        "ee_p": np.empty((rows, 3)),
        "ee_q": np.empty((rows, 4)),
        "ee_p_b": np.empty((rows, 3)),
        "ee_q_b": np.empty((rows, 4)),
    }


def _torso_path(trajectory: TorsoTrajectory, t_phys: FloatArray, dt: float) -> tuple:
    """The torso's true path on the physics grid ``t_phys`` (s): position, orientation,
    velocity, angular velocity, and the accelerations over each physics step (so that the
    velocity at the step's end is the path's; zero after the last)."""
    torso_p, torso_q, torso_v, torso_w = trajectory.interpolate(trajectory.t[0] + t_phys)
    torso_a = np.zeros_like(torso_v)
    torso_alpha = np.zeros_like(torso_w)
    torso_a[:-1] = np.diff(torso_v, axis=0) / dt
    torso_alpha[:-1] = np.diff(torso_w, axis=0) / dt
    return torso_p, torso_q, torso_v, torso_w, torso_a, torso_alpha


@dataclass
class MeasuredBody:
    """The take's measured body parts on the physics grid: their mocap geoms, the standard
    parts they replace, and each step's pose (``pos`` (K, m, 3), m, and ``quat`` (K, m, 4),
    w, x, y, z, in Σ_I; a capsule's z axis along its segment)."""

    geoms: list[MeasuredGeom]
    replaced: frozenset[str]
    pos: FloatArray
    quat: FloatArray


def measured_body(trajectory: TorsoTrajectory, t_phys: FloatArray) -> MeasuredBody | None:
    """The parts the take measures (:func:`sracomp.body.measured.measured_capsules`, at each
    of its samples with its own torso pose, the ends carried to Σ_I and interpolated linearly
    onto ``t_phys``, s from the take's start), or None when it measures none."""
    if trajectory.segments is None:
        return None
    hq = trajectory.head_q
    local = np.array([measured_capsules(trajectory.p[k], trajectory.q[k], trajectory.segments[k],
                                        None if hq is None else hq[k])
                      for k in range(len(trajectory.t))])  # fmt: skip
    have = np.all(np.isfinite(local), axis=(0, 2))
    if not have.any():
        return None
    rot = np.array([quat_to_matrix(q) for q in trajectory.q])
    caps = local[:, have]
    ends = trajectory.p[:, None, None, :] + np.einsum(
        "kij,kmej->kmei", rot, caps[:, :, :6].reshape(len(rot), -1, 2, 3))
    t = trajectory.t[0] + t_phys
    flat = ends.reshape(len(rot), -1)
    at = np.column_stack([np.interp(t, trajectory.t, flat[:, c]) for c in range(flat.shape[1])])
    at = at.reshape(len(t), -1, 2, 3)
    a, b = at[:, :, 0], at[:, :, 1]
    axis = b - a
    length = np.linalg.norm(axis, axis=2)
    u = axis / np.maximum(length, 1e-12)[..., None]
    quat = np.zeros((*u.shape[:2], 4))  # the rotation taking z onto u: (1 + u_z, −u_y, u_x, 0)
    quat[..., 0], quat[..., 1], quat[..., 2] = 1.0 + u[..., 2], -u[..., 1], u[..., 0]
    flip = quat[..., 0] < 1e-9  # u = −z: half a turn about x
    quat[flip] = [0.0, 1.0, 0.0, 0.0]
    quat /= np.linalg.norm(quat, axis=2, keepdims=True)
    quat[length < 1e-9] = [1.0, 0.0, 0.0, 0.0]
    names = [MEASURED_PARTS[i][0] for i in np.flatnonzero(have)]
    geoms = [MeasuredGeom(name, float(caps[0, j, 6]), float(np.median(length[:, j])) / 2.0)
             for j, name in enumerate(names)]  # fmt: skip
    return MeasuredBody(geoms, frozenset(replaced_parts(have)), 0.5 * (a + b), quat)


def _renderer(world: MujocoWorld, video: VideoOptions | None) -> _VideoRenderer | None:
    """The offscreen renderer of ``video``, or None (none asked, or no OpenGL backend: then
    ``video.messages`` says why and the run goes on without video)."""
    if video is None:
        return None
    try:
        return _VideoRenderer(world, video)
    except VideoUnavailableError as exc:
        video.messages.append(f"no video: {exc}")
        return None


def _viewer(world: MujocoWorld) -> Any:
    """MuJoCo's interactive viewer on ``world`` (needs a display: a one-line error without)."""
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise SracompError("--view needs a display (DISPLAY is not set); use --video instead")
    import mujoco.viewer

    return mujoco.viewer.launch_passive(world.model, world.data)


def simulate_mujoco(
    controller: CompensationController,
    trajectory: TorsoTrajectory,
    sensor: Sampler,
    q0: FloatArray,
    *,
    physics_rate: float = 1000.0,
    servo: Servo = SERVOS["realistic"],
    home_window: float = 0.5,
    log_every: int = 4,
    meta: dict[str, Any] | None = None,
    video: VideoOptions | None = None,
    view: bool = False,
    progress: Callable[[float], None] | None = None,
    home_at: float | None = None,
    contacts: bool = True,
) -> SimulationResult:
    """Run ``controller`` on ``trajectory`` in MuJoCo; the result is logged every
    ``log_every`` physics steps, in the kinematic simulator's format (plus actual joint speeds).
    ``contacts``: the arm's links and the wearer touch (``meta["contacts"]`` counts the steps
    and the peak force); off, they pass through each other.

    ``video`` renders the run offscreen; where no OpenGL backend works, the run completes
    without video and ``video.messages`` says why. ``view`` opens MuJoCo's interactive viewer
    (needs a display).
    """
    samples, arrivals, nominal, period = sense(controller, trajectory, sensor)
    sub = max(1, round(period * physics_rate))  # the physics grid: sub steps a period
    dt = period / sub
    k_total = nominal.shape[0]
    t_phys = (nominal[:, None] + (np.arange(sub) * dt)[None, :]).reshape(-1)
    path = _torso_path(trajectory, t_phys, dt)
    torso_p, torso_q = path[0], path[1]
    world = MujocoWorld(controller, torso_p[0], torso_q[0], q0, timestep=dt, servo=servo,
                        contacts=contacts, body=measured_body(trajectory, t_phys))  # fmt: skip
    arm = controller.arm
    n = arm.n
    rows = np.arange(0, k_total * sub, log_every)
    m_total = rows.shape[0]
    log = _log_arrays(m_total, n)
    renderer = _renderer(world, video)
    viewer = _viewer(world) if view else None
    plant = _MujocoPlant(world, controller, path, t_phys, rows, log, renderer, viewer)
    try:
        loop = control_loop(
            controller,
            samples,
            arrivals,
            plant,
            home_window=home_window,
            progress=progress,
            progress_every=64,
            home_at=home_at,
        )
    finally:
        if renderer is not None:
            renderer.close()
            video.messages.append(f"wrote {renderer.frames} frames to {video.path}")  # type: ignore[union-attr]
        if viewer is not None:
            viewer.close()
    meta = dict(meta or {})
    meta.update(
        contacts=plant.contacts.as_dict(dt) if contacts else None,
        engine="mujoco",
        physics_dt=dt,
        servo=vars(servo),
        servo_kp=world.kp.tolist(),
        servo_kd=world.kd.tolist(),
    )
    return SimulationResult(
        t=t_phys[rows] - t_phys[0] + nominal[0],
        torso_p=torso_p[rows],
        torso_q=torso_q[rows],
        q=log["q"],
        qdot=log["qdot"],
        ee_p=log["ee_p"],
        ee_q=log["ee_q"],
        ee_p_b=log["ee_p_b"],
        ee_q_b=log["ee_q_b"],
        **loop.result_fields(),
        meta=meta,
        qvel_actual=log["qvel"],
    )


@dataclass
class ContactLog:
    """The arm's contacts with the wearer over a run (the model lets only those touch,
    :data:`~sracomp.sim.mujoco_model.WEARER_CONTYPE`): physics steps with any, the peak
    normal force (N, one contact's), when the first came (s) and which geoms touched first."""

    steps: int = 0
    peak_force: float = 0.0
    first_at: float | None = None
    first_pair: str = ""
    _force: FloatArray = field(default_factory=lambda: np.zeros(6), repr=False)

    def add(self, world: MujocoWorld, t: float) -> None:
        """Count the contacts of ``world``'s step ending at ``t`` (s)."""
        model, data, mj = world.model, world.data, world.mj
        self.steps += 1
        for j in range(data.ncon):
            mj.mj_contactForce(model, data, j, self._force)
            self.peak_force = max(self.peak_force, abs(float(self._force[0])))
        if self.first_at is None:
            c = data.contact[0]
            names = [mj.mj_id2name(model, mj.mjtObj.mjOBJ_GEOM, g) or f"geom {g}"
                     for g in (c.geom1, c.geom2)]  # fmt: skip
            self.first_at, self.first_pair = float(t), " ~ ".join(names)

    def as_dict(self, dt: float) -> dict[str, object]:
        """metrics.json's ``meta.contacts`` (physics step ``dt``, s)."""
        return {"steps": self.steps, "seconds": self.steps * dt,
                "peak_normal_force_n": self.peak_force, "first_at_s": self.first_at,
                "first_pair": self.first_pair}  # fmt: skip


class _MujocoPlant:
    """MuJoCo as the plant of :func:`~sracomp.sim.loop.control_loop`: each command is held
    for the physics steps of ``t_phys`` (s) before its end time, the torso driven along its true
    path; every ``log_every``-th step is logged (rows ``rows``), frames rendered, the viewer
    synced."""

    def __init__(
        self,
        world: MujocoWorld,
        controller: CompensationController,
        path: tuple[FloatArray, ...],
        t_phys: FloatArray,
        rows: np.ndarray,
        log: dict[str, np.ndarray],
        renderer: _VideoRenderer | None,
        viewer: object | None,
    ) -> None:
        self.world, self.controller = world, controller
        self.path, self.t_phys = path, t_phys
        self.rows, self.log = rows, log
        self.renderer, self.viewer = renderer, viewer
        self.r, self.i = 0, 0
        self.ws = controller.arm.workspace()
        self.sync_every = max(1, round(1 / (60 * world.model.opt.timestep)))
        self.contacts = ContactLog()

    def measured_q(self) -> FloatArray:
        return self.world.q

    def ee_world(self) -> tuple[FloatArray, FloatArray]:
        return self.world.ee()

    def hold(self, qdot: FloatArray, until: float) -> None:
        world, log, rows, t_phys = self.world, self.log, self.rows, self.t_phys
        while self.i < len(t_phys) and t_phys[self.i] < until - 1e-12:
            i = self.i
            self.i += 1
            world.set_torso(*(x[i] for x in self.path))
            world.set_body(i)
            world.step(qdot)
            if world.data.ncon:
                self.contacts.add(world, t_phys[i])
            if self.r < len(rows) and rows[self.r] == i:
                r, q = self.r, world.q
                log["q"][r] = q
                log["qdot"][r] = qdot
                log["qvel"][r] = world.qdot
                log["ee_p"][r], log["ee_q"][r] = world.ee()
                self.controller.arm.update_pose(q, self.ws)
                log["ee_p_b"][r] = self.ws.p
                log["ee_q_b"][r] = matrix_to_quat(self.ws.rot)
                self.r += 1
            if self.renderer is not None:
                self.renderer.maybe_render(self.t_phys[i], self.controller, world)
            if self.viewer is not None and i % self.sync_every == 0:
                self.viewer.sync()  # type: ignore[attr-defined]


class _VideoRenderer:
    """Offscreen frames (side | front) with the EE path trailed and a time / error overlay."""

    def __init__(self, world: MujocoWorld, options: VideoOptions) -> None:
        mj = world.mj
        self.world = world
        self.options = options
        self.next_t = 0.0
        self.trail: list[FloatArray] = []
        self.next_trail = 0.0
        self.ee0: FloatArray | None = None
        self.frames = 0
        self.still_saved = False
        check_offscreen_gl()
        try:
            self.renderer = mj.Renderer(world.model, options.height, options.width)
        except Exception as exc:
            raise VideoUnavailableError(
                f"no offscreen OpenGL ({type(exc).__name__}: {exc}); set MUJOCO_GL=egl or "
                "osmesa and install libegl1/libosmesa6"
            ) from None
        self.writer = _open_writer(options)

    def maybe_render(
        self, t: float, controller: CompensationController, world: MujocoWorld
    ) -> None:
        if t + 1e-9 < self.next_t:
            return
        self.next_t += 1.0 / self.options.fps
        mj = world.mj
        ee, _ = world.ee()
        if self.ee0 is None or controller.home is None:
            self.ee0 = ee
        if t >= self.next_trail:
            self.trail.append(ee)
            self.next_trail += self.options.trail_every
        views = []
        for cam in ("side", "front"):
            self.renderer.update_scene(world.data, camera=cam)
            scene = self.renderer.scene
            marks = [(p, 0.008, (1.0, 0.55, 0.0, 1.0)) for p in self.trail[-200:]]
            # where the EE should stay: a translucent sphere larger than the wrist around it
            marks.append((self.ee0, 0.045, (0.1, 0.85, 0.2, 0.35)))
            for p, radius, rgba in marks:
                if scene.ngeom >= scene.maxgeom:
                    break
                mj.mjv_initGeom(
                    scene.geoms[scene.ngeom],
                    mj.mjtGeom.mjGEOM_SPHERE,
                    np.array([radius, 0, 0]),
                    p,
                    np.eye(3).reshape(-1),
                    np.array(rgba, dtype=np.float32),
                )
                scene.ngeom += 1
            views.append(self.renderer.render())
        frame = np.concatenate(views, axis=1)
        err = 1000.0 * float(np.linalg.norm(ee - self.ee0))
        frame = _overlay(frame, f"t = {t:5.2f} s   EE error {err:5.1f} mm")
        self.writer.append(frame)
        self.frames += 1
        still = self.options.still_at
        if still is not None and t >= still and not self.still_saved:
            from PIL import Image

            path = self.options.path.rsplit(".", 1)[0] + ".png"
            Image.fromarray(frame).save(path, optimize=True)
            self.options.messages.append(f"wrote the frame at t = {t:.2f} s to {path}")
            self.still_saved = True

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()


class VideoUnavailableError(SracompError):
    """Offscreen rendering is not possible here."""


def check_offscreen_gl() -> None:
    """Raise VideoUnavailableError where creating a renderer would abort the process.

    MuJoCo fixes its OpenGL backend at import from ``MUJOCO_GL`` (default GLFW, which needs a
    display); a GLFW context without a display aborts the interpreter instead of raising.
    """
    import os

    backend = os.environ.get("MUJOCO_GL", "glfw").lower()
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if backend == "glfw" and not display:
        raise VideoUnavailableError(
            "MuJoCo was loaded for a window (MUJOCO_GL unset or glfw) but there is no display; "
            "set MUJOCO_GL=egl (or osmesa) before starting"
        )


def _overlay(frame: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    draw.rectangle((0, 0, img.width, 22), fill=(0, 0, 0))
    legend = "   |  left: side view, right: front view  |  green: EE home, orange: EE path"
    draw.text((8, 5), text + legend, fill=(255, 255, 255))
    return np.asarray(img)


class _GifWriter:
    def __init__(self, path: str, fps: float) -> None:
        self.path, self.fps, self.frames = path, fps, []

    def append(self, frame: np.ndarray) -> None:
        from PIL import Image

        self.frames.append(Image.fromarray(frame).quantize(colors=128))

    def close(self) -> None:
        if self.frames:
            self.frames[0].save(
                self.path,
                save_all=True,
                append_images=self.frames[1:],
                duration=int(1000 / self.fps),
                loop=0,
            )


class _Mp4Writer:
    def __init__(self, path: str, fps: float) -> None:
        import imageio.v2 as imageio

        self._w = imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8)

    def append(self, frame: np.ndarray) -> None:
        self._w.append_data(frame)

    def close(self) -> None:
        self._w.close()


def _open_writer(options: VideoOptions) -> _GifWriter | _Mp4Writer:
    """An MP4 writer (imageio + ffmpeg) for .mp4, else a GIF writer (Pillow)."""
    if options.path.lower().endswith(".mp4"):
        try:
            return _Mp4Writer(options.path, options.fps)
        except (ImportError, RuntimeError, OSError) as exc:
            gif = options.path[:-4] + ".gif"
            options.messages.append(f"no MP4 encoder ({exc}); writing {gif} instead")
            options.path = gif
    return _GifWriter(options.path, options.fps)

"""The arm model: a URDF loaded with Pinocchio, reduced to the chain from the base to the EE.

:class:`ArmModel` is the immutable description (Pinocchio's *model*); :class:`ArmWorkspace` holds
the per-step buffers (Pinocchio's *data*) so the control step allocates as little as possible.
Everything is expressed in the arm base frame Σ_B: EE position ``p_E^B`` (m), EE orientation
``R_E^B`` and the 6×n geometric Jacobian ``J_M^B`` (linear rows first, then angular; the paper's
``J_M^B`` in Eq. 5), with joint positions in rad (or m for prismatic joints).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from sracomp.errors import RobotModelError, UnknownNameError
from sracomp.spatial import FloatArray

#: Built-in arms: name -> (URDF file in ``sracomp/kinematics/robots``, base frame, EE frame).
BUILTIN_ARMS: dict[str, tuple[str, str, str]] = {
    "gen3lite": ("gen3lite.urdf", "base_link", "tool_frame"),
    "panda": ("panda.urdf", "panda_link0", "panda_link8"),
}
#: Joint acceleration limits (rad/s²) of the built-in arms. Panda: Franka Emika's published
#: joint limits ("Robot and interface specifications": 15, 7.5, 10, 12.5, 15, 20, 20 rad/s²).
#: Gen3 lite: Kinova publishes none; 5 rad/s² on every joint is sracomp's assumption (about a
#: fifth of a second from rest to its 1.6 rad/s speed limit).
BUILTIN_ACCELERATION: dict[str, tuple[float, ...]] = {
    "gen3lite": (5.0,) * 6,
    "panda": (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
}
#: Joint acceleration limit assumed for a URDF arm, which has none (rad/s²); set your arm's.
DEFAULT_ACCELERATION = 10.0

# Stand-in bound written into the URDF for a continuous joint so that Pinocchio parses it as a
# plain 1-DoF revolute joint (nq = 1) instead of a (cos, sin) pair; sracomp then treats the joint
# as unbounded in position.
_CONTINUOUS_BOUND = 1.0e4


@dataclass(frozen=True)
class JointLimits:
    """Joint limits of the controlled joints, in joint order.

    Attributes:
        lower: lowest joint positions (rad or m); ``-inf`` where unbounded.
        upper: highest joint positions (rad or m); ``+inf`` where unbounded.
        velocity: symmetric joint speed limits (rad/s or m/s), all > 0.
        acceleration: symmetric joint acceleration limits (rad/s² or m/s²), > 0; ``inf`` (the
            default) where none applies.
    """

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    acceleration: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.acceleration is None:
            object.__setattr__(self, "acceleration", np.full(np.shape(self.lower), np.inf))
        for name in ("lower", "upper", "velocity", "acceleration"):
            arr = np.array(getattr(self, name), dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        n = self.lower.shape[0]
        if self.upper.shape != (n,) or self.velocity.shape != (n,):
            raise RobotModelError("joint limit vectors have different lengths")
        if np.any(np.isnan(self.lower)) or np.any(np.isnan(self.upper)):
            raise RobotModelError("joint position limits must not be NaN")
        if np.any(self.lower >= self.upper):
            raise RobotModelError("every joint needs lower < upper position limit")
        if not np.all(np.isfinite(self.velocity)) or np.any(self.velocity <= 0.0):
            raise RobotModelError("every joint needs a finite velocity limit > 0")
        if self.acceleration.shape != (n,) or np.any(~(self.acceleration > 0.0)):
            raise RobotModelError("joint acceleration limits must be > 0 (inf: none)")

    def within(self, q: FloatArray, tol: float = 0.0) -> bool:
        """True if every joint of ``q`` lies in ``[lower - tol, upper + tol]``."""
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def search_box(self) -> tuple[FloatArray, FloatArray]:
        """Finite ranges to search joint positions in (rad or m): a continuous joint
        (unbounded both ways) one turn, ±π; a joint bounded one way only one turn from its
        bound; a finite range as it is — beyond ±π too (e.g. a Kinova Jaco's [0.82, 5.46]) —
        capped at ±2π. For the posture search's starts and bounds and the reach check's
        restarts."""
        lo, hi = self.lower.copy(), self.upper.copy()
        both = ~np.isfinite(lo) & ~np.isfinite(hi)
        lo[both], hi[both] = -math.pi, math.pi
        only_lo = np.isfinite(lo) & ~np.isfinite(hi)
        hi[only_lo] = lo[only_lo] + 2 * math.pi
        only_hi = ~np.isfinite(lo) & np.isfinite(hi)
        lo[only_hi] = hi[only_hi] - 2 * math.pi
        return np.maximum(lo, -2 * math.pi), np.minimum(hi, 2 * math.pi)


@dataclass(frozen=True)
class ChainGeometry:
    """A serial chain's constant geometry (see :meth:`ArmModel.chain_geometry`): ``rot``,
    ``trans`` (n + 1, the placements of the joints and, last, the EE frame in their parent
    joint's frame; m), ``axis`` (n, unit, in the joint's own frame) and ``prismatic`` (n, 1
    for a prismatic joint)."""

    rot: FloatArray
    trans: FloatArray
    axis: FloatArray
    prismatic: FloatArray


@dataclass
class ArmWorkspace:
    """Per-step buffers of one :class:`ArmModel` (not shared between threads).

    After :meth:`ArmModel.update`, ``p`` holds ``p_E^B`` (m), ``rot`` holds ``R_E^B`` and ``jac``
    holds ``J_M^B`` (6×n, linear rows first).
    """

    data: object
    p: FloatArray
    rot: FloatArray
    jac: FloatArray
    q_full: FloatArray = field(repr=False)


class ArmModel:
    """A serial arm from a URDF, as seen from its base frame Σ_B.

    Joints that do not move the EE relative to the base (a gripper's fingers, a mobile base, the
    joints above the chosen base frame) are locked at zero; the remaining joints, from the base
    to the EE frame, are the controlled joints ``q`` in URDF tree order.

    Args:
        urdf: path of the URDF file.
        base_frame: name of the link/frame used as Σ_B (default: the URDF's root link).
        ee_frame: name of the link/frame used as Σ_E (default: the single leaf link).
        limits: override of the URDF's joint limits (see :meth:`with_limits`).
    """

    def __init__(
        self,
        urdf: str | Path,
        base_frame: str | None = None,
        ee_frame: str | None = None,
        *,
        name: str | None = None,
        velocity_limit: float | FloatArray | None = None,
    ) -> None:
        import pinocchio as pin  # the arm model is the one core module that needs Pinocchio

        self._pin = pin
        path = Path(urdf)
        #: Things a user should be told about how the URDF was read (no I/O here).
        self.notes: list[str] = []
        full, continuous, root_link, leaves, trimmed = _load_full_model(pin, path)
        base_id = _frame_id(full, base_frame, path, "base") if base_frame else None
        if base_id is None:
            base_id = _frame_id(full, f"link:{root_link}", path, "base")
        ee_id = self._ee_frame_id(full, ee_frame, path, leaves, trimmed)
        base_frame = full.frames[base_id].name
        ee_frame = full.frames[ee_id].name
        chain = _controlled_chain(full, base_id, ee_id, base_frame, ee_frame)
        lock = [j for j in range(1, full.njoints) if j not in chain]
        model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full

        self.name = name or path.stem
        self.urdf_path = path
        self.base_frame = base_frame
        self.ee_frame = ee_frame
        self.model = model
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self.n = int(model.nv)
        # the reduced model keeps every frame, in order: find them again by name and type
        self._ee_id = model.getFrameId(ee_frame, full.frames[ee_id].type)
        self._base_id = model.getFrameId(base_frame, full.frames[base_id].type)
        # Σ_B is not moved by any controlled joint, so its placement in the model root is constant.
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        base = data.oMf[self._base_id]
        self._r_root_b = np.array(base.rotation)
        self._p_root_b = np.array(base.translation)
        self._base_is_root = bool(
            np.allclose(self._r_root_b, np.eye(3)) and np.allclose(self._p_root_b, 0.0)
        )
        self.limits = self._urdf_limits(model, continuous, velocity_limit, name, path)
        self.masses = tuple(float(model.inertias[j].mass) for j in range(1, model.njoints))

    def _ee_frame_id(self, full: object, ee_frame: str | None, path: Path, leaves: list[str],
                     trimmed: dict) -> int:  # fmt: skip
        """The EE frame asked for, or the one leaf link left once gripper joints are locked
        (said in :attr:`notes`)."""
        if ee_frame is not None:
            return _frame_id(full, ee_frame, path, "EE")
        ends = sorted({end for end, _ in trimmed.values()})
        if len(ends) != 1:
            raise RobotModelError(
                f"URDF {path} has several leaf links ({', '.join(leaves)}); "
                "choose one with --ee-frame"
            )
        grippers = sorted(j for _, joints in trimmed.values() for j in joints)
        if grippers:
            self.notes.append(
                f"{path.name}: gripper joint{'s' if len(grippers) > 1 else ''} "
                f"{', '.join(grippers)} locked; the EE is link {ends[0]!r} (choose another "
                "with --ee-frame)"
            )
        return _frame_id(full, f"link:{ends[0]}", path, "EE")

    def _urdf_limits(self, model: object, continuous: set[str],
                     velocity_limit: float | FloatArray | None, name: str | None,
                     path: Path) -> JointLimits:  # fmt: skip
        """The controlled joints' limits: the URDF's positions (continuous joints unbounded)
        and speeds (or ``velocity_limit``), the built-in arm's accelerations or the default."""
        lower = np.array(model.lowerPositionLimit, dtype=np.float64)
        upper = np.array(model.upperPositionLimit, dtype=np.float64)
        for i, jname in enumerate(self.joint_names):
            if jname in continuous:
                lower[i], upper[i] = -math.inf, math.inf
        vel = np.array(model.velocityLimit, dtype=np.float64)
        if velocity_limit is not None:
            vel = _per_joint(velocity_limit, self.n, "velocity limit")
        missing = [self.joint_names[i] for i in range(self.n) if not vel[i] > 0.0]
        if missing:
            raise RobotModelError(
                f"joints {', '.join(missing)} have no velocity limit in {path}; "
                "give one with --velocity-limit"
            )
        acc = np.full(self.n, DEFAULT_ACCELERATION)
        if name in BUILTIN_ACCELERATION and len(BUILTIN_ACCELERATION[name]) == self.n:
            acc = np.array(BUILTIN_ACCELERATION[name])
        try:
            return JointLimits(lower, upper, vel, acc)
        except RobotModelError as exc:
            raise RobotModelError(f"{path}: {exc}") from exc

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        """Pickled as its recipe — URDF path, frames, name and limits — and rebuilt from the URDF
        where it is unpickled (a process pool's or a cluster's worker): Pinocchio's model and
        data are not picklable, and the URDF gives the very same model again."""
        return (_rebuild_arm, (str(self.urdf_path), self.base_frame, self.ee_frame, self.name,
                               self.limits))  # fmt: skip

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def builtin(cls, name: str) -> ArmModel:
        """One of the arms shipped with sracomp (``gen3lite``, ``panda``)."""
        if name not in BUILTIN_ARMS:
            raise UnknownNameError("robot", name, list(BUILTIN_ARMS))
        fname, base, ee = BUILTIN_ARMS[name]
        path = resources.files("sracomp.kinematics") / "robots" / fname
        with resources.as_file(path) as p:
            return cls(p, base, ee, name=name)

    @classmethod
    def load(
        cls,
        robot: str,
        base_frame: str | None = None,
        ee_frame: str | None = None,
        velocity_limit: float | FloatArray | None = None,
    ) -> ArmModel:
        """A built-in arm by name, or any URDF by path (``robot`` ending in ``.urdf``)."""
        if robot in BUILTIN_ARMS and base_frame is None and ee_frame is None:
            arm = cls.builtin(robot)
            return arm.with_limits(velocity=velocity_limit) if velocity_limit is not None else arm
        if robot in BUILTIN_ARMS:
            fname = BUILTIN_ARMS[robot][0]
            path = resources.files("sracomp.kinematics") / "robots" / fname
            with resources.as_file(path) as p:
                return cls(p, base_frame, ee_frame, name=robot, velocity_limit=velocity_limit)
        if not robot.endswith(".urdf") and not Path(robot).exists():
            raise UnknownNameError("robot (or URDF path)", robot, list(BUILTIN_ARMS))
        return cls(robot, base_frame, ee_frame, velocity_limit=velocity_limit)

    def with_limits(
        self,
        velocity: float | FloatArray | None = None,
        lower: FloatArray | None = None,
        upper: FloatArray | None = None,
        acceleration: float | FloatArray | None = None,
    ) -> ArmModel:
        """A copy of this arm with some joint limits overridden (scalars broadcast)."""
        lim = self.limits

        def pick(value: float | FloatArray | None, old: FloatArray, label: str) -> FloatArray:
            return old if value is None else _per_joint(value, self.n, label)

        new = object.__new__(ArmModel)
        new.__dict__.update(self.__dict__)
        new.limits = replace(
            lim,
            lower=pick(lower, lim.lower, "lower limit"),
            upper=pick(upper, lim.upper, "upper limit"),
            velocity=pick(velocity, lim.velocity, "velocity limit"),
            acceleration=pick(acceleration, lim.acceleration, "acceleration limit"),
        )
        return new

    def base_rotation_in_root(self) -> FloatArray:
        """Orientation of Σ_B in the URDF root frame (constant)."""
        return self._r_root_b.copy()

    def base_position_in_root(self) -> FloatArray:
        """Position of Σ_B's origin in the URDF root frame (m, constant)."""
        return self._p_root_b.copy()

    def __repr__(self) -> str:
        return (
            f"ArmModel(name={self.name!r}, n={self.n}, base_frame={self.base_frame!r}, "
            f"ee_frame={self.ee_frame!r})"
        )

    # ------------------------------------------------------------------ kinematics
    def workspace(self) -> ArmWorkspace:
        """Fresh preallocated buffers for :meth:`update`."""
        return ArmWorkspace(
            data=self.model.createData(),
            p=np.zeros(3),
            rot=np.eye(3),
            jac=np.zeros((6, self.n)),
            q_full=np.zeros(self.model.nq),
        )

    def update(self, q: FloatArray, ws: ArmWorkspace) -> None:
        """Fill ``ws`` with the EE pose and Jacobian in Σ_B at joint positions ``q``.

        ``ws.p`` = ``p_E^B`` (m), ``ws.rot`` = ``R_E^B``, ``ws.jac`` = ``J_M^B`` (6×n; the linear
        rows are the velocity of the EE origin, the angular rows the EE angular velocity, both in
        Σ_B coordinates).
        """
        pin = self._pin
        jac = pin.computeFrameJacobian(
            self.model, ws.data, q, self._ee_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        pose = ws.data.oMf[self._ee_id]
        if self._base_is_root:
            ws.p[:] = pose.translation
            ws.rot[:] = pose.rotation
            ws.jac[:] = jac
        else:
            rt = self._r_root_b.T
            ws.p[:] = rt @ (pose.translation - self._p_root_b)
            ws.rot[:] = rt @ pose.rotation
            ws.jac[:3] = rt @ jac[:3]
            ws.jac[3:] = rt @ jac[3:]

    @property
    def base_is_root(self) -> bool:
        """True if Σ_B is the URDF root frame (no base transform to apply)."""
        return self._base_is_root

    def frame_jacobian_raw(
        self, q: FloatArray, ws: ArmWorkspace
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Pinocchio's EE Jacobian (LOCAL_WORLD_ALIGNED), position and rotation in the root.

        Not yet expressed in Σ_B when the base is not the root (the compiled path does that).
        """
        pin = self._pin
        jac = pin.computeFrameJacobian(
            self.model, ws.data, q, self._ee_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        pose = ws.data.oMf[self._ee_id]
        return jac, pose.translation, pose.rotation

    def update_pose(self, q: FloatArray, ws: ArmWorkspace) -> None:
        """Fill only ``ws.p`` and ``ws.rot`` (EE pose in Σ_B) at ``q``; cheaper than update."""
        pin = self._pin
        pin.forwardKinematics(self.model, ws.data, q)
        pose = pin.updateFramePlacement(self.model, ws.data, self._ee_id)
        if self._base_is_root:
            ws.p[:] = pose.translation
            ws.rot[:] = pose.rotation
        else:
            rt = self._r_root_b.T
            ws.p[:] = rt @ (pose.translation - self._p_root_b)
            ws.rot[:] = rt @ pose.rotation

    def jacobian_derivatives(self, q: FloatArray, ws: ArmWorkspace) -> FloatArray:
        """``∂J_M^B/∂q_k`` for every joint k, (n, 6, n), from Pinocchio's Jacobian time
        variation with q̇ = e_k (exact, no finite differences); also fills ``ws`` as
        :meth:`update` does."""
        pin = self._pin
        q = np.asarray(q, dtype=np.float64)
        self.update(q, ws)
        out = np.empty((self.n, 6, self.n))
        e = np.zeros(self.n)
        rt = self._r_root_b.T
        for k in range(self.n):
            e[k] = 1.0
            pin.computeJointJacobiansTimeVariation(self.model, ws.data, q, e)
            dj = pin.getFrameJacobianTimeVariation(
                self.model, ws.data, self._ee_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )
            e[k] = 0.0
            if self._base_is_root:
                out[k] = dj
            else:
                out[k, :3] = rt @ dj[:3]
                out[k, 3:] = rt @ dj[3:]
        return out

    def chain_geometry(self) -> ChainGeometry:
        """The controlled chain's constant geometry in Pinocchio's convention (frame j =
        frame j−1 · placement j · motion of joint j, the root's frame before joint 1): what a
        kernel needs to place the joints' origins and axes without Pinocchio
        (:func:`sracomp.compensation.keep_clear.chain_points`).

        Raises:
            RobotModelError: a joint that is not a single revolute or prismatic axis.
        """
        pin, model = self._pin, self.model
        data = model.createData()
        q = pin.neutral(model)
        pin.computeJointJacobians(model, data, q)
        rot = np.zeros((self.n + 1, 3, 3))
        trans = np.zeros((self.n + 1, 3))
        axis = np.zeros((self.n, 3))
        prismatic = np.zeros(self.n, dtype=np.int64)
        for j in range(1, model.njoints):
            if model.joints[j].nv != 1 or model.parents[j] != j - 1:
                raise RobotModelError(
                    f"joint {model.names[j]} of {self.name} is not one axis of a serial chain: "
                    "the wearer's clearance (keep_clear) needs revolute or prismatic joints"
                )
            placement = model.jointPlacements[j]
            rot[j - 1], trans[j - 1] = placement.rotation, placement.translation
            motion = data.oMi[j].actInv(pin.Motion(data.J[:, model.joints[j].idx_v]))
            w, v = np.array(motion.angular), np.array(motion.linear)
            revolute = np.linalg.norm(w) > 0.5
            axis[j - 1] = w / np.linalg.norm(w) if revolute else v / np.linalg.norm(v)
            prismatic[j - 1] = 0 if revolute else 1
        frame = model.frames[self._ee_id]
        if _frame_parent_joint(model, self._ee_id) != self.n:
            raise RobotModelError(f"the EE frame of {self.name} is not on its last joint")
        rot[self.n], trans[self.n] = frame.placement.rotation, frame.placement.translation
        return ChainGeometry(rot, trans, axis, prismatic)

    def joint_origins(self, q: FloatArray) -> FloatArray:
        """Origins of the controlled joints in Σ_B (n, 3; m) at ``q`` (allocates)."""
        pin = self._pin
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, np.asarray(q, dtype=np.float64))
        root = np.array([data.oMi[j].translation for j in range(1, self.model.njoints)])
        return (root - self._p_root_b) @ self._r_root_b

    def points_of(self, qs: FloatArray) -> FloatArray:
        """The base's origin, every joint's origin and the EE in Σ_B (m) at each row of ``qs``
        ((rows, n + 2, 3)): :meth:`joint_origins` and :meth:`fk` for many rows at once, one
        Pinocchio data for all (the clearance of a whole run, issue 37)."""
        pin = self._pin
        data = self.model.createData()
        qs = np.asarray(qs, dtype=np.float64)
        out = np.zeros((len(qs), self.n + 2, 3))
        for i, q in enumerate(qs):
            pin.forwardKinematics(self.model, data, q)
            for j in range(1, self.model.njoints):
                out[i, j] = data.oMi[j].translation
            out[i, -1] = pin.updateFramePlacement(self.model, data, self._ee_id).translation
        root = out[:, 1:]
        out[:, 1:] = (root - self._p_root_b) @ self._r_root_b
        return out

    def fk(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """EE position ``p_E^B`` (m) and orientation ``R_E^B`` at ``q`` (allocates)."""
        ws = self.workspace()
        self.update_pose(np.asarray(q, dtype=np.float64), ws)
        return ws.p.copy(), ws.rot.copy()

    def jacobian(self, q: FloatArray) -> FloatArray:
        """The 6×n Jacobian ``J_M^B`` at ``q`` (allocates; not hot path)."""
        ws = self.workspace()
        self.update(np.asarray(q, dtype=np.float64), ws)
        return ws.jac.copy()


def _per_joint(value: float | FloatArray, n: int, label: str) -> FloatArray:
    """One value for every joint, or exactly n values."""
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size == 1:
        return np.full(n, float(arr[0]))
    if arr.size != n:
        raise RobotModelError(f"{label} needs 1 or {n} values, got {arr.size}")
    return arr.copy()


def _frame_parent_joint(model: object, frame_id: int) -> int:
    frame = model.frames[frame_id]  # type: ignore[attr-defined]
    if hasattr(frame, "parentJoint"):  # Pinocchio >= 3
        return int(frame.parentJoint)
    return int(frame.parent)


_GRIPPER = re.compile(r"grip|finger|jaw|claw|hand_?joint", re.IGNORECASE)
_KINDS = {"link": ("BODY",), "joint": ("JOINT", "FIXED_JOINT"), "frame": ("OP_FRAME",)}


def _frame_id(model: object, name: str, path: Path, label: str) -> int:
    """The frame ``name`` of ``model`` (``link:NAME`` / ``joint:NAME`` pick one kind).

    A name that several frames share (a link and a joint of the same name, as in some
    description packages) is a one-line error listing the candidates.
    """
    kind, _, bare = name.partition(":") if ":" in name else ("", "", name)
    if kind and kind not in _KINDS:
        raise RobotModelError(f"{label} frame {name!r}: qualifier must be link:, joint: or frame:")
    frames = model.frames  # type: ignore[attr-defined]
    kinds = {v: k for k, vs in _KINDS.items() for v in vs}
    matches = [
        i
        for i, f in enumerate(frames)
        if f.name == bare and (not kind or kinds.get(str(f.type).rsplit(".", 1)[-1]) == kind)
    ]
    if not matches:
        known = ", ".join(f.name for f in frames if f.name != "universe")
        raise RobotModelError(f"unknown {label} frame {name!r} in {path}; frames: {known}")
    if len(matches) > 1:
        candidates = ", ".join(
            f"{kinds.get(str(frames[i].type).rsplit('.', 1)[-1], 'frame')}:{bare}" for i in matches
        )
        raise RobotModelError(
            f"{label} frame {bare!r} is ambiguous in {path.name}: several frames have that name "
            f"({candidates}); name one of them"
        )
    return matches[0]


def _prepare_urdf(
    xml_text: str, path: Path
) -> tuple[str, set[str], str, list[str], dict[str, tuple[str, list[str]]]]:
    """Validate a URDF's XML, turn continuous joints into wide revolute ones.

    Returns the rewritten XML, the names of the continuous joints, the root link, the leaf
    links (links that are no joint's parent) and, per leaf, the link the EE defaults to once
    trailing gripper joints are left out (a moving joint whose name or child link says grip,
    finger, jaw or claw) with the joints left out.
    """
    try:
        root = ET.fromstring(xml_text)
    except ET.ParseError as exc:
        raise RobotModelError(f"URDF {path} is not valid XML: {exc}") from exc
    if root.tag != "robot":
        raise RobotModelError(f"URDF {path} has root element <{root.tag}>, expected <robot>")
    links = [el.get("name", "") for el in root.findall("link")]
    parents, children = set(), set()
    continuous: set[str] = set()
    for joint in root.findall("joint"):
        p, c = joint.find("parent"), joint.find("child")
        if p is None or c is None:
            raise RobotModelError(f"URDF {path}: joint {joint.get('name')!r} lacks parent/child")
        parents.add(p.get("link"))
        children.add(c.get("link"))
        if joint.get("type") == "continuous":
            continuous.add(joint.get("name", ""))
            joint.set("type", "revolute")
            lim = joint.find("limit")
            if lim is None:
                lim = ET.SubElement(joint, "limit")
                lim.set("effort", "0")
                lim.set("velocity", "0")
            lim.set("lower", str(-_CONTINUOUS_BOUND))
            lim.set("upper", str(_CONTINUOUS_BOUND))
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise RobotModelError(f"URDF {path} must have exactly one root link, found {roots}")
    leaves = [name for name in links if name not in parents]
    into = {}  # child link -> (joint name, type, parent link)
    for joint in root.findall("joint"):
        into[joint.find("child").get("link")] = (  # type: ignore[union-attr]
            joint.get("name", ""),
            joint.get("type", ""),
            joint.find("parent").get("link"),  # type: ignore[union-attr]
        )
    trimmed: dict[str, tuple[str, list[str]]] = {}
    for leaf in leaves:
        cur, dropped = leaf, []
        while cur in into:
            jname, jtype, parent = into[cur]
            moving = jtype not in ("fixed", "floating", "planar")
            if not (moving and (_GRIPPER.search(jname) or _GRIPPER.search(cur))):
                break
            dropped.append(jname)
            cur = parent
        trimmed[leaf] = (cur, dropped)
    text = ET.tostring(root, encoding="unicode") if continuous else xml_text
    return text, continuous, roots[0], leaves, trimmed


@contextlib.contextmanager
def _native_stderr() -> Iterator[Callable[[], list[str]]]:
    """Catch what native code (urdfdom, inside Pinocchio) writes to file descriptor 2 while the
    block runs; yields a callable returning those lines once the block is done. Python's own
    stderr is untouched. Where fd 2 cannot be redirected, nothing is caught."""
    caught: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:
        yield lambda: caught
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        sys.stderr.flush()
        os.dup2(tmp.fileno(), 2)
        try:
            yield lambda: caught
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            caught.extend(tmp.read().decode("utf-8", errors="replace").splitlines())


def _rebuild_arm(
    urdf: str, base_frame: str, ee_frame: str, name: str, limits: JointLimits
) -> ArmModel:
    """The arm :meth:`ArmModel.__reduce__` describes."""
    arm = ArmModel(urdf, base_frame, ee_frame, name=name)
    return arm.with_limits(limits.velocity, limits.lower, limits.upper, limits.acceleration)


def _load_full_model(pin: object, path: Path) -> tuple:
    """The URDF's whole Pinocchio model and what :func:`_prepare_urdf` learnt of it
    (continuous joints, root link, leaf links, gripper joints trimmed); one-line
    RobotModelErrors naming the element urdfdom complains about."""
    if path.is_dir():
        raise RobotModelError(f"{path} is a folder, not a URDF file")
    if not path.is_file():
        raise RobotModelError(f"URDF not found: {path}")
    try:
        xml_text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotModelError(f"cannot read URDF {path}: {exc}") from exc
    xml_text, continuous, root_link, leaves, trimmed = _prepare_urdf(xml_text, path)
    with _native_stderr() as parser_said:
        try:
            full = pin.buildModelFromXML(xml_text)
        except (RuntimeError, ValueError) as exc:
            failure: Exception | None = exc
        else:
            failure = None
    if failure is not None:
        # urdfdom prints its reasons (on several lines each) to the C stderr; the first one
        # names the element at fault, so it goes into the one-line error
        first = next(
            (ln.split("Error:", 1)[1].strip() for ln in parser_said() if "Error:" in ln), ""
        )
        why = f"{first} ({failure})" if first else str(failure)
        raise RobotModelError(f"Pinocchio cannot load URDF {path}: {why}") from failure
    return full, continuous, root_link, leaves, trimmed


def _controlled_chain(full: object, base_id: int, ee_id: int, base_frame: str,
                      ee_frame: str) -> list[int]:  # fmt: skip
    """The joints between the base and EE frames (all 1-DoF), the ones the arm controls."""
    base_joint = _frame_parent_joint(full, base_id)
    ee_joint = _frame_parent_joint(full, ee_id)
    ee_support = set(full.supports[ee_joint].tolist()) - {0}
    base_support = set(full.supports[base_joint].tolist()) - {0}
    if not base_support <= ee_support:
        raise RobotModelError(
            f"EE frame {ee_frame!r} is not on a chain below base frame {base_frame!r}"
        )
    chain = sorted(ee_support - base_support)
    if not chain:
        raise RobotModelError(f"no joint moves {ee_frame!r} relative to {base_frame!r}")
    for j in chain:
        jm = full.joints[j]
        if jm.nq != 1 or jm.nv != 1:
            raise RobotModelError(
                f"joint {full.names[j]!r} ({jm.shortname()}) is not a 1-DoF joint; "
                "only revolute, continuous and prismatic joints can be controlled"
            )
    return chain

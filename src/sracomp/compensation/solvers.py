"""Inverse-kinematics solvers of the compensation problem (the paper's Section III-C).

Every solver maps one :class:`TaskState` (everything in the arm base frame Σ_B) to joint
velocities θ̇_M (rad/s). They share the small interface of :class:`Solver`, so NBM, RJM and the
later ones are interchangeable in the controller and in the benchmarks. Limits are not their
business: the controller clamps afterwards (Section IV-D).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from sracomp.compensation.filtering import PseudoInverse, nullspace_projector
from sracomp.errors import ConfigError
from sracomp.spatial import FloatArray

AXES = ("x", "y", "z")


@dataclass
class TaskState:
    """Inputs of one solver step, all in Σ_B coordinates (filled in place by the controller).

    Attributes:
        jac: J_M^B, 6×n (rows v_x, v_y, v_z, ω_x, ω_y, ω_z; m/rad and rad/rad).
        v_b: EE linear velocity the moving base causes, to cancel (m/s). Under P1 it is the
            base velocity v_B; with torso rotation the linear part of J_B ẋ_B.
        w_b: EE angular velocity the moving base causes, to cancel (rad/s; zero under P1).
        dp_e: EE position correction Δp_E, home minus current (m).
        d_eps: vector part Δε of the orientation error ΔQ (dimensionless, ≈ half the angle).
        q: current joint positions (rad).
        q_ref: the working configuration to stay near (rad; the posture at homing).
        lower, upper: joint velocity bounds (rad/s) that keep the joints within their position
            and speed limits over the step (for solvers that enforce limits themselves).
        target_p, target_rot: where the EE must be in Σ_B at the end of the step to be where it
            was at homing (m; rotation matrix), for pose-tracking solvers.
        dt: control period (s).
    """

    jac: FloatArray
    v_b: FloatArray = field(default_factory=lambda: np.zeros(3))
    w_b: FloatArray = field(default_factory=lambda: np.zeros(3))
    dp_e: FloatArray = field(default_factory=lambda: np.zeros(3))
    d_eps: FloatArray = field(default_factory=lambda: np.zeros(3))
    q: FloatArray = field(default_factory=lambda: np.zeros(0))
    q_ref: FloatArray = field(default_factory=lambda: np.zeros(0))
    lower: FloatArray = field(default_factory=lambda: np.zeros(0))
    upper: FloatArray = field(default_factory=lambda: np.zeros(0))
    target_p: FloatArray = field(default_factory=lambda: np.zeros(3))
    target_rot: FloatArray = field(default_factory=lambda: np.eye(3))
    dt: float = 1.0 / 60.0

    @classmethod
    def zeros(cls, n: int, dt: float = 1.0 / 60.0) -> TaskState:
        """A zeroed task for an n-joint arm (bounds ±inf)."""
        return cls(
            jac=np.zeros((6, n)),
            q=np.zeros(n),
            q_ref=np.zeros(n),
            lower=np.full(n, -np.inf),
            upper=np.full(n, np.inf),
            dt=dt,
        )


class Solver(Protocol):
    """What the controller needs of a solver.

    ``needs_target`` asks the controller to fill ``target_p``/``target_rot``;
    ``enforces_limits`` says the solution already respects ``lower``/``upper`` (the controller
    still clamps, as a safety net that then changes nothing).
    """

    name: str
    needs_target: bool
    enforces_limits: bool

    def reset(self) -> None:
        """Forget any state from a previous run (warm starts, chosen axes)."""
        ...

    def solve(self, task: TaskState) -> FloatArray:
        """Joint velocities θ̇_M (rad/s, length n) for ``task``."""
        ...


class _Stateless:
    """Defaults of the Solver interface for solvers without state."""

    needs_target = False
    enforces_limits = False

    def reset(self) -> None:
        """Nothing to forget."""


def _gain(value: float | tuple[float, float, float], label: str) -> FloatArray:
    g = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()
    if not np.all(np.isfinite(g)) or np.any(g < 0.0):
        raise ConfigError(f"{label} must be finite and >= 0, got {value}")
    return g


class NoCompensation(_Stateless):
    """Baseline ``none``: the joints are held (θ̇ = 0), the EE rides on the body."""

    name = "none"

    def __init__(self, n: int) -> None:
        self._zero = np.zeros(n)

    def solve(self, task: TaskState) -> FloatArray:
        """Always zero joint velocity."""
        return self._zero

    def __repr__(self) -> str:
        return "NoCompensation()"


class NBM(_Stateless):
    """Nullspace-based method (the paper's Eqs. for NBM).

    ``θ̇_M = J_Mv† (−v_B + K_P Δp_E) + N ξ₀``, ``N = E − J_Mv⁺ J_Mv``, ``ξ₀ = J_Mω† K_O Δε``
    (``ξ₀ = J_Mω† (K_O Δε − ω_B)`` when the base rotation is compensated; ω_B = 0 under P1).

    ``J_Mv†`` and ``J_Mω†`` are the configured pseudo-inverse (SVF by default, Section IV-C); the
    projector N uses the exact Moore–Penrose inverse as the paper defines it, so the secondary
    motion N ξ₀ lies exactly in the nullspace of J_Mv. The paper's NBM has no position feedback
    (``position_feedback=False``, K_P unused), so drift can build up; ``True`` adds it.
    """

    def __init__(
        self,
        pinv: PseudoInverse,
        k_o: float | tuple[float, float, float] = 2.0,
        k_p: float | tuple[float, float, float] = 5.0,
        position_feedback: bool = False,
    ) -> None:
        self.pinv = pinv
        self.k_o = _gain(k_o, "k_o")
        self.k_p = _gain(k_p, "k_p")
        self.position_feedback = bool(position_feedback)
        self.name = "nbm_fb" if position_feedback else "nbm"

    def primary(self, task: TaskState) -> FloatArray:
        """Primary task: ``J_Mv† (−v_B [+ K_P Δp_E])``."""
        rhs = -task.v_b
        if self.position_feedback:
            rhs = rhs + self.k_p * task.dp_e
        return self.pinv(task.jac[:3]) @ rhs

    def secondary(self, task: TaskState) -> FloatArray:
        """Secondary task projected into the primary's nullspace: ``N ξ₀``."""
        xi0 = self.pinv(task.jac[3:]) @ (self.k_o * task.d_eps - task.w_b)
        return nullspace_projector(task.jac[:3]) @ xi0

    def solve(self, task: TaskState) -> FloatArray:
        """θ̇_M = primary + N ξ₀."""
        return self.primary(task) + self.secondary(task)

    def __repr__(self) -> str:
        return (
            f"NBM(pinv={self.pinv!r}, k_o={self.k_o.tolist()}, k_p={self.k_p.tolist()}, "
            f"position_feedback={self.position_feedback})"
        )


class RJM(_Stateless):
    """Reconstructed Jacobian method (the paper's 5×6 ``J_MR``).

    ``J_MR = [J_Mv; J_Mω,a; J_Mω,b]`` keeps the linear rows and the two angular rows other than the
    released axis (the paper releases ω_x, keeping ω_y and ω_z), and
    ``θ̇_M = J_MR† [−v_B + K_P Δp_E; K_O,a Δε_a − ω_B,a; K_O,b Δε_b − ω_B,b]`` (ω_B = 0 under P1).

    ``release="auto"`` picks the released axis at every step as the one whose removal leaves
    the best-conditioned ``J_MR`` (largest smallest singular value); it switches only when
    another axis is better by ``switch_margin`` (20 %), so it does not chatter.
    """

    def __init__(
        self,
        pinv: PseudoInverse,
        k_p: float | tuple[float, float, float] = 5.0,
        k_o: float | tuple[float, float, float] = 2.0,
        release: str = "x",
        switch_margin: float = 1.2,
    ) -> None:
        if release not in (*AXES, "auto"):
            raise ConfigError(f"rjm_release must be one of x, y, z, auto, not {release!r}")
        self.pinv = pinv
        self.k_p = _gain(k_p, "k_p")
        self.k_o = _gain(k_o, "k_o")
        self.auto = release == "auto"
        self.switch_margin = switch_margin
        self._initial = "x" if self.auto else release
        self._chosen = False
        self._set_release(self._initial)
        self.name = "rjm"

    def _set_release(self, release: str) -> None:
        self.release = release
        self.kept_axes = tuple(i for i, a in enumerate(AXES) if a != release)
        self.rows = (0, 1, 2, *(3 + i for i in self.kept_axes))

    def reset(self) -> None:
        """Back to the initial released axis."""
        self._set_release(self._initial)
        self._chosen = False

    def choose_release(self, jac: FloatArray) -> str:
        """The axis whose release leaves the best-conditioned J_MR (with hysteresis)."""
        sig = {}
        for i, axis in enumerate(AXES):
            rows = [0, 1, 2] + [3 + k for k in range(3) if k != i]
            sig[axis] = np.linalg.svd(jac[rows], compute_uv=False)[-1]
        best = max(sig, key=sig.__getitem__)
        if not self._chosen or sig[best] > self.switch_margin * sig[self.release]:
            self._set_release(best)
        self._chosen = True
        return self.release

    def reconstructed_jacobian(self, jac: FloatArray) -> FloatArray:
        """``J_MR`` (5×n): the rows of J_M^B named by :attr:`rows`."""
        return jac[list(self.rows)]

    def task_vector(self, task: TaskState) -> FloatArray:
        """The 5-vector ``[−v_B + K_P Δp_E; K_O Δε − ω_B (kept axes)]``."""
        kept = list(self.kept_axes)
        return np.concatenate(
            (
                -task.v_b + self.k_p * task.dp_e,
                self.k_o[kept] * task.d_eps[kept] - task.w_b[kept],
            )
        )

    def solve(self, task: TaskState) -> FloatArray:
        """θ̇_M = J_MR† · task vector."""
        if self.auto:
            self.choose_release(task.jac)
        return self.pinv(self.reconstructed_jacobian(task.jac)) @ self.task_vector(task)

    def __repr__(self) -> str:
        return (
            f"RJM(pinv={self.pinv!r}, k_p={self.k_p.tolist()}, k_o={self.k_o.tolist()}, "
            f"release={self.release!r})"
        )

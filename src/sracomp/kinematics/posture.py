"""The working configuration q0: EE at a target in front of the chest, chosen for compensation.

The paper's Fig. 2 shows the arm moved from its calibration pose to a *local working position*
for an inspection task. sracomp's default is the configuration that

* puts the EE at ``target`` in Σ_H: by default 0.40 m in front of the torso frame origin (T8, in
  the chest), half-way between the shoulder and the sagittal plane, at T8 height;
* maximises the smallest singular value of the position Jacobian ``J_Mv`` (how fast the EE can
  move in its worst direction, which is what limits compensation under a joint speed limit), of
  the paper's reconstructed 5×6 Jacobian ``J_MR`` and of the full 6×6 Jacobian (angular rows
  scaled by 0.3 m), so that neither position nor orientation tasks start near a singularity
  (mid-range is no good criterion: the Gen3 lite's wrist is singular at J5 = 0);
* keeps every joint at least ``margin`` (0.6 rad, or a tenth of its range) from its limits and
  is pushed further away by a soft barrier; and points the tool forward when it costs nothing;
* among the local optima found, is the one whose **worst case over the torso excursion**
  (the torso displaced by ±``excursion`` along each axis of Σ_H, the EE held in the world — what
  the presets and a standing user do) keeps the largest smallest singular value of ``J_Mv`` and
  ``J_MR`` and the largest joint-limit margin: a posture that is good only where it starts is
  not good for compensation.

The local optimisation is SciPy's SLSQP with analytic gradients: the reach constraint's gradient
is the position Jacobian, a singular value's is ``∂σ/∂q_k = uᵀ (∂J/∂q_k) v`` with ``∂J/∂q_k``
from Pinocchio's Jacobian time variation (:meth:`ArmModel.jacobian_derivatives`), the barrier's
and the pointing term's are closed forms. Deterministic for a given seed. This module is pure
maths; :mod:`sracomp.io.posture_cache` keeps results on disk and ships the built-in arms'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sracomp.errors import RobotModelError
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.reach import ReachShell
from sracomp.spatial import FloatArray

#: Below this smallest singular value of J_Mv (m/rad) a posture is called poorly conditioned.
POOR_SIGMA = 0.08
#: Rows of J_M kept by the paper's RJM (releases ω_x).
RJM_ROWS = (0, 1, 2, 4, 5)
_SCALE6 = np.array([1.0] * 3 + [0.3] * 3)  # angular rows × 0.3 m: comparable units
_BARRIER = 0.3  # rad, length scale of the joint-limit barrier


def default_target(mount: Mount) -> FloatArray:
    """EE target in Σ_H (m): 0.40 m forward, half-way to the midline, at torso-frame height."""
    return np.array([0.40, 0.5 * float(mount.p_hb[1]), 0.0])


@dataclass(frozen=True)
class PostureReport:
    """A working configuration and how well it suits compensation.

    Attributes:
        q: joint positions (rad).
        target_h: the EE target in Σ_H (m).
        sigma_position: smallest singular value of J_Mv at q (m/rad).
        sigma_rjm: smallest singular value of the paper's J_MR at q.
        worst_sigma_position, worst_sigma_rjm: the same, worst over the torso excursion.
        limit_margin: smallest distance of a joint from its limits at q (rad).
        worst_limit_margin: the same, worst over the excursion.
        excursion: the torso displacement checked, along each axis of Σ_H (m).
    """

    q: FloatArray
    target_h: FloatArray
    sigma_position: float
    sigma_rjm: float
    worst_sigma_position: float
    worst_sigma_rjm: float
    limit_margin: float
    worst_limit_margin: float
    excursion: float

    @property
    def poorly_conditioned(self) -> bool:
        """True when J_Mv's smallest singular value drops below :data:`POOR_SIGMA`."""
        return self.worst_sigma_position < POOR_SIGMA

    def warning(self) -> str | None:
        """One line for the user when the posture is poorly conditioned, else None."""
        if not self.poorly_conditioned:
            return None
        return (
            f"warning: the working posture is poorly conditioned: the EE's slowest direction "
            f"moves {self.worst_sigma_position:.3f} m/rad (at q0 {self.sigma_position:.3f}; "
            f"below {POOR_SIGMA} m/rad compensation is slow and noisy): move the target "
            "closer with --target x,y,z (torso frame, m) or give --q0"
        )

    def as_dict(self) -> dict[str, object]:
        """For JSON outputs (rad, m, m/rad)."""
        return {
            "q0": [float(x) for x in self.q],
            "target_h": [float(x) for x in self.target_h],
            "sigma_position": self.sigma_position,
            "sigma_rjm": self.sigma_rjm,
            "worst_sigma_position": self.worst_sigma_position,
            "worst_sigma_rjm": self.worst_sigma_rjm,
            "limit_margin": self.limit_margin,
            "worst_limit_margin": self.worst_limit_margin,
            "excursion": self.excursion,
        }


def _sigma_min(mat: FloatArray) -> tuple[float, FloatArray, FloatArray]:
    """Smallest singular value of ``mat`` and its left and right singular vectors."""
    u, s, vt = np.linalg.svd(mat, full_matrices=False)
    return float(s[-1]), u[:, -1], vt[-1]


class _Problem:
    """Cost, constraint and their gradients for one arm, mount and target (see module)."""

    def __init__(self, arm: ArmModel, mount: Mount, target_h: FloatArray, margin: float) -> None:
        self.arm = arm
        self.target_b = mount.r_hb.T @ (target_h - mount.p_hb)
        self.forward_b = mount.r_hb.T @ np.array([1.0, 0.0, 0.0])
        lim = arm.limits
        lo = np.maximum(lim.lower, -math.pi)
        hi = np.minimum(lim.upper, math.pi)
        m = np.minimum(margin, 0.1 * (hi - lo))
        self.lo, self.hi = lo + m, hi - m
        self.ws = arm.workspace()
        self.rows = np.array(RJM_ROWS if arm.n >= 5 else (0, 1, 2))

    def cost_and_grad(self, q: FloatArray) -> tuple[float, FloatArray]:
        """``−σ(J_Mv) − ½σ(J_MR) − σ(S J_M) + 0.05 barrier + 0.1 pointing`` and its gradient."""
        arm, ws = self.arm, self.ws
        dj = arm.jacobian_derivatives(q, ws)  # (k, 6, n); fills ws at q
        jac = ws.jac
        cost = 0.0
        grad = np.zeros(arm.n)
        for weight, rows, scale in (
            (1.0, np.arange(3), None),
            (0.5, self.rows, None),
            (1.0, np.arange(6), _SCALE6),
        ):
            mat = jac[rows] if scale is None else jac * scale[:, None]
            sigma, u, v = _sigma_min(mat)
            cost -= weight * sigma
            d = dj[:, rows] if scale is None else dj * scale[None, :, None]
            grad -= weight * np.einsum("i,kij,j->k", u, d, v)
        z = ws.rot[:, 2]
        cost += 0.1 * (1.0 - float(z @ self.forward_b))
        grad -= 0.1 * np.cross(jac[3:].T, z) @ self.forward_b  # ∂z/∂q_k = ω_k × z
        below, above = q - self.lo, self.hi - q
        near_lo = below <= above
        e = np.exp(-np.minimum(below, above) / _BARRIER)
        cost += 0.05 * float(np.sum(e))
        grad += 0.05 * e / _BARRIER * np.where(near_lo, -1.0, 1.0)
        return cost, grad

    def reach_error(self, q: FloatArray) -> FloatArray:
        self.arm.update_pose(q, self.ws)
        return self.ws.p - self.target_b

    def reach_jacobian(self, q: FloatArray) -> FloatArray:
        self.arm.update(q, self.ws)
        return self.ws.jac[:3].copy()

    def reach(self, q: FloatArray, target_b: FloatArray, iters: int = 100) -> FloatArray:
        """Damped least squares from ``q`` towards ``target_b``, within the bounds."""
        ws = self.ws
        for _ in range(iters):
            self.arm.update(q, ws)
            e = target_b - ws.p
            if float(e @ e) < 1e-18:
                break
            jv = ws.jac[:3]
            q = np.clip(q + jv.T @ np.linalg.solve(jv @ jv.T + 1e-4 * np.eye(3), e), *self.bounds)
        return q

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        return self.lo, self.hi

    def solve(self, q: FloatArray) -> FloatArray | None:
        """A local optimum from ``q`` that reaches the target, or None."""
        # imported here: SciPy's optimizer costs 0.6 s of start-up, and a shipped or cached
        # posture (the live nodes' case) never searches
        from scipy.optimize import minimize

        q = self.reach(q, self.target_b)
        res = minimize(
            self.cost_and_grad,
            q,
            jac=True,
            method="SLSQP",
            bounds=list(zip(self.lo, self.hi, strict=True)),
            constraints=[{"type": "eq", "fun": self.reach_error, "jac": self.reach_jacobian}],
            options={"maxiter": 40, "ftol": 1e-6},
        )
        x = np.clip(res.x, self.lo, self.hi)
        return x if np.linalg.norm(self.reach_error(x)) < 1e-6 else None


def posture_report(
    arm: ArmModel,
    mount: Mount,
    q: FloatArray,
    target_h: FloatArray | None = None,
    excursion: float = 0.10,
) -> PostureReport:
    """How well ``q`` suits compensation: conditioning and joint margins at q and over the
    torso excursion (the EE held in the world while the torso moves ±``excursion`` along each
    axis of Σ_H; the postures there are found by damped least squares from q)."""
    target_h = default_target(mount) if target_h is None else np.asarray(target_h, dtype=float)
    prob = _Problem(arm, mount, target_h, margin=0.0)
    lim = arm.limits
    rows = prob.rows

    def measure(qx: FloatArray) -> tuple[float, float, float]:
        jac = arm.jacobian(qx)
        margin = float(np.min(np.minimum(qx - lim.lower, lim.upper - qx)))
        return _sigma_min(jac[:3])[0], _sigma_min(jac[rows])[0], margin

    s3, s5, margin = measure(np.asarray(q, dtype=float))
    worst = [s3, s5, margin]
    for axis in range(3):
        for sign in (-1.0, 1.0):
            d = np.zeros(3)
            d[axis] = sign * excursion
            target_b = mount.r_hb.T @ (target_h - d - mount.p_hb)
            qd = prob.reach(np.asarray(q, dtype=float), target_b, iters=30)
            worst = [min(a, b) for a, b in zip(worst, measure(qd), strict=True)]
    return PostureReport(
        np.array(q, dtype=float), target_h, s3, s5, worst[0], worst[1], margin, worst[2],
        excursion,
    )  # fmt: skip


def find_posture(
    arm: ArmModel,
    mount: Mount,
    target_h: FloatArray | None = None,
    *,
    starts: int = 8,
    seed: int = 0,
    margin: float = 0.6,
    excursion: float = 0.10,
    initial: FloatArray | None = None,
    criterion: str = "worst_case",
) -> PostureReport:
    """The working configuration (see the module docstring) and its report.

    ``initial`` (e.g. a known good posture) is tried first, then ``starts`` seeded random
    starts; among the solutions the one with the best worst case over the excursion wins
    (``criterion="nominal"``: the lowest cost at q0 alone, sracomp 0.1's choice).

    Raises:
        RobotModelError: if no start reaches the target within the joint limits less
            ``margin``.
    """
    target_h = default_target(mount) if target_h is None else np.asarray(target_h, dtype=float)
    prob = _Problem(arm, mount, target_h, margin)
    shell = ReachShell.of(arm, np.clip(np.zeros(arm.n), prob.lo, prob.hi))
    if shell.margin(prob.target_b)[0] < 0.0:
        dist = float(np.linalg.norm(prob.target_b - shell.centre))
        raise RobotModelError(
            f"arm {arm.name!r} cannot reach {np.round(target_h, 3).tolist()} m in the torso "
            f"frame: it is {dist:.2f} m from the arm's shoulder, which reaches "
            f"{shell.r_min:.2f}–{shell.r_max:.2f} m; give a reachable --target x,y,z (torso "
            "frame, m) or move the mount with --mount-offset"
        )
    rng = np.random.default_rng(seed)
    guesses = [] if initial is None else [np.clip(np.asarray(initial, dtype=float), *prob.bounds)]
    guesses += [rng.uniform(prob.lo, prob.hi) for _ in range(starts)]
    extra = 3 * starts  # more random starts, only if none of the first reached the target
    best: PostureReport | None = None
    best_score = -math.inf
    found: list[FloatArray] = []
    k = 0
    while k < len(guesses):
        guess = guesses[k]
        k += 1
        if k == len(guesses) and best is None and extra > 0:
            guesses += [rng.uniform(prob.lo, prob.hi) for _ in range(extra)]
            extra = 0
        q = prob.solve(guess)
        if q is None or any(np.allclose(q, other, atol=1e-3) for other in found):
            continue
        found.append(q)
        rep = posture_report(arm, mount, q, target_h, excursion)
        score = rep.worst_sigma_position + 0.5 * rep.worst_sigma_rjm + 0.02 * rep.worst_limit_margin
        if score > best_score:
            best, best_score = rep, score
    if best is None:
        raise RobotModelError(
            f"arm {arm.name!r} cannot place its EE at {np.round(target_h, 3).tolist()} m in the "
            "torso frame within its joint limits: give a reachable --target x,y,z (torso frame, "
            "m), move the mount with --mount-offset, or give --q0"
        )
    return best


def suggest_target(
    arm: ArmModel, mount: Mount, starts: int = 2
) -> tuple[FloatArray, PostureReport] | None:
    """A target in Σ_H (m) near the default whose posture has the best worst-case σ(J_Mv):
    forward 0.25–0.45 m, height −0.10–0.10 m, half-way to the midline (None: none reached)."""
    base = default_target(mount)
    best: tuple[FloatArray, PostureReport] | None = None
    for x in (0.25, 0.30, 0.35, 0.40, 0.45):
        for z in (-0.10, 0.0, 0.10):
            target = np.array([x, base[1], z])
            try:
                rep = find_posture(arm, mount, target, starts=starts)
            except RobotModelError:
                continue
            if best is None or rep.worst_sigma_position > best[1].worst_sigma_position:
                best = (target, rep)
    return best


def working_configuration(
    arm: ArmModel,
    mount: Mount,
    target_h: FloatArray | None = None,
    **kwargs: object,
) -> FloatArray:
    """Joint positions q0 (rad) of :func:`find_posture` (no cache; see
    :mod:`sracomp.io.posture_cache` for the cached one)."""
    return find_posture(arm, mount, target_h, **kwargs).q  # type: ignore[arg-type]

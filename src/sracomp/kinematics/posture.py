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
  is pushed further away by a soft barrier; and points the tool forward when it costs nothing.
  When no start reaches the target that far from the limits the search asks for less
  (:data:`MARGINS`: 0.3, 0.15, then 0 rad) and the report says which margin it used. The
  search box is the joints' real range: a continuous joint's one turn ±π, a finite range as
  the URDF gives it, beyond ±π too (capped at ±2π);
* among the local optima found, is the one whose **worst case over the torso excursion**
  (the torso displaced by ±``excursion`` along each axis of Σ_H, the EE held in the world — what
  the presets and a standing user do) keeps the largest smallest singular value of ``J_Mv`` and
  ``J_MR`` and the largest joint-limit margin: a posture that is good only where it starts is
  not good for compensation.

When the target is the default one and no posture reaches it, or the best is poorly
conditioned (:data:`POOR_SIGMA`), the **target** is searched too (:func:`search_target`):
points in front of the chest, outside the trunk (:data:`TORSO_BOX`) and within the arm's reach
from the mount, ranked cheaply (damped least squares from the box's centre, the worst case over
the excursion), the best few searched in full; the report's ``note`` says what was chosen. A
search makes at most ``max_solves`` local solves (deterministic) and stops at ``time_cap``
seconds whatever happens, so it never runs for minutes.

With the wearer's clearance (``keep``, issue 37) the search is another
(:func:`clear_posture`): damped least squares from random starts onto the default target and
targets away from the head, each posture judged by its worst clearance over the same torso
excursion, the largest winning (up to the one asked), then the joint margin and conditioning.

The local optimisation is SciPy's SLSQP with analytic gradients: the reach constraint's gradient
is the position Jacobian, a singular value's is ``∂σ/∂q_k = uᵀ (∂J/∂q_k) v`` with ``∂J/∂q_k``
from Pinocchio's Jacobian time variation (:meth:`ArmModel.jacobian_derivatives`), the barrier's
and the pointing term's are closed forms. Deterministic for a given seed. This module is pure
maths; :mod:`sracomp.io.posture_cache` keeps results on disk and ships the built-in arms'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from sracomp.errors import RobotModelError
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.ik import dls_ik
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.reach import ReachShell
from sracomp.spatial import FloatArray, quat_from_rotvec, quat_to_matrix

#: Below this smallest singular value of J_Mv (m/rad) a posture is called poorly conditioned.
POOR_SIGMA = 0.08
#: The joint-limit margins a search falls back to, in order, after the one asked for (rad).
MARGINS = (0.6, 0.3, 0.15, 0.0)
#: The clearance search (:func:`clear_posture`): random starts per target, the fraction of
#: the clearance asked below which no posture is taken, and how far below the best worst case
#: over the excursion (m) a posture may keep and still compete on joint margin and conditioning.
CLEAR_STARTS, LEAST_CLEARANCE, CLEAR_TOLERANCE = 24, 0.25, 0.005
#: The smallest margin a search asks for before none (rad).
LEAST_MARGIN = min(m for m in MARGINS if m > 0.0)
#: Most local solves one search makes (over margins, starts and targets), and its wall-clock
#: cap (s): a search of an arm whose solves are slow ends, found or not, instead of running on.
MAX_SOLVES = 48
TIME_CAP = 20.0
#: The wearer's trunk as a box in the T8 frame Σ_H (m: x back–front, y right–left, z down–up
#: from the T8 origin): an adult chest is about 0.25 m deep and 0.35 m wide, the trunk runs
#: from the pelvis 0.5 m below T8 to the neck 0.3 m above.
TORSO_BOX = ((-0.15, 0.12), (-0.18, 0.18), (-0.55, 0.3))
#: Rows of J_M kept by the paper's RJM (releases ω_x).
RJM_ROWS = (0, 1, 2, 4, 5)
_SCALE6 = np.array([1.0] * 3 + [0.3] * 3)  # angular rows × 0.3 m: comparable units
_BARRIER = 0.3  # rad, length scale of the joint-limit barrier


def torso_contains(point: FloatArray) -> bool:
    """True when ``point`` (m, Σ_H) lies inside :data:`TORSO_BOX`."""
    return all(lo < float(x) < hi for x, (lo, hi) in zip(point, TORSO_BOX, strict=True))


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
        margin_used: the joint-limit margin the search asked for and found (rad; NaN: not
            searched, e.g. a given q0).
        note: what the search decided beyond the asked-for (a smaller margin, another
            target), one line for the user; empty when nothing.
        clearance: the smallest surface distance (m) of the links the joints move from the
            wearer's head, neck, trunk and shoulder support, when the search kept one (NaN:
            not searched with a clearance).
        rotation: the torso rotation also checked, about each axis of Σ_H through T8 (rad; 0:
            translations only), the EE's pose (position and orientation) held in the world.
        worst_sigma_full: the smallest singular value of the whole Jacobian (position and
            orientation rows) over the rotations (NaN when ``rotation`` is 0).
        worst_clearance: ``clearance``'s worst case over the excursion (and the rotations),
            the postures damped least squares reaches there from q (NaN: not searched with a
            clearance).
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
    margin_used: float = math.nan
    note: str = ""
    clearance: float = math.nan
    rotation: float = 0.0
    worst_sigma_full: float = math.nan
    worst_clearance: float = math.nan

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
            "margin_used": self.margin_used,
            **({} if math.isnan(self.clearance) else {"clearance": self.clearance,
                                                      "worst_clearance": self.worst_clearance}),
            **({} if not self.rotation else {"rotation": self.rotation,
                                             "worst_sigma_full": self.worst_sigma_full}),
            "note": self.note,
        }


class _Budget:
    """Local solves left and the wall-clock deadline of one search; ``keep`` solves are held
    back (for a later part of the search) until it is set to 0 again."""

    def __init__(self, solves: int, seconds: float) -> None:
        import time

        self._clock = time.monotonic
        self.left = solves
        self.keep = 0
        self.deadline = self._clock() + seconds

    def spend(self) -> bool:
        """Take one solve; False when none is left beyond ``keep`` or the time is up."""
        if self.left <= self.keep or self._clock() > self.deadline:
            return False
        self.left -= 1
        return True


def _sigma_min(mat: FloatArray) -> tuple[float, FloatArray, FloatArray]:
    """Smallest singular value of ``mat`` and its left and right singular vectors."""
    u, s, vt = np.linalg.svd(mat, full_matrices=False)
    return float(s[-1]), u[:, -1], vt[-1]


class Constraint(Protocol):
    """The wearer's clearance the posture keeps (:class:`sracomp.body.keep_clear.KeepClear`:
    it lives above this layer): ``clearance`` (m) asked, ``smallest(q)`` (m) what q keeps,
    ``nearest(q)`` that distance with the link's and the body capsule's names."""

    clearance: float

    def smallest(self, q: FloatArray) -> float: ...

    def nearest(self, q: FloatArray) -> tuple[float, str, str]: ...


class _Problem:
    """Cost, constraint and their gradients for one arm, mount and target (see module)."""

    def __init__(self, arm: ArmModel, mount: Mount, target_h: FloatArray, margin: float) -> None:
        self.arm, self.mount = arm, mount
        self.target_b = mount.r_hb.T @ (target_h - mount.p_hb)
        self.forward_b = mount.r_hb.T @ np.array([1.0, 0.0, 0.0])
        lo, hi = arm.limits.search_box()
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

    def reached(self, q: FloatArray, target_b: FloatArray | None = None) -> FloatArray | None:
        """The posture damped least squares from ``q`` within the bounds gets to put the EE on
        ``target_b`` (Σ_B, m; default the problem's target) within 0.1 mm, or None."""
        target_b = self.target_b if target_b is None else target_b
        q = self.reach(q, target_b)
        self.arm.update_pose(q, self.ws)
        return q if float(np.linalg.norm(self.ws.p - target_b)) < 1e-4 else None

    def reach_jacobian(self, q: FloatArray) -> FloatArray:
        self.arm.update(q, self.ws)
        return self.ws.jac[:3].copy()

    def reach(self, q: FloatArray, target_b: FloatArray, iters: int = 100) -> FloatArray:
        """Damped least squares from ``q`` towards ``target_b``, within the bounds."""
        return dls_ik(self.arm, self.ws, q, target_b, self.bounds, iters=iters, adaptive=False)

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        return self.lo, self.hi

    def solve(self, q: FloatArray) -> FloatArray | None:
        """A local optimum from ``q`` that reaches the target, or None."""
        # imported here: SciPy's optimizer costs 0.6 s of start-up, and a shipped or cached
        # posture (the live nodes' case) never searches
        from scipy.optimize import minimize

        q = self.reach(q, self.target_b)
        constraints = [{"type": "eq", "fun": self.reach_error, "jac": self.reach_jacobian}]
        res = minimize(
            self.cost_and_grad,
            q,
            jac=True,
            method="SLSQP",
            bounds=list(zip(self.lo, self.hi, strict=True)),
            constraints=constraints,
            options={"maxiter": 40, "ftol": 1e-6},
        )
        x = np.clip(res.x, self.lo, self.hi)
        if np.linalg.norm(self.reach_error(x)) >= 1e-6:
            return None
        return x


def posture_report(
    arm: ArmModel,
    mount: Mount,
    q: FloatArray,
    target_h: FloatArray | None = None,
    excursion: float = 0.10,
    rotation: float = 0.0,
    keep: Constraint | None = None,
) -> PostureReport:
    """How well ``q`` suits compensation: conditioning and joint margins at q and over the
    torso excursion (the EE held in the world while the torso moves ±``excursion`` along each
    axis of Σ_H; the postures there are found by damped least squares from q) and, with
    ``rotation`` (rad) > 0, the torso turned ±``rotation`` about each axis of Σ_H through T8
    with the EE's whole pose held (damped least squares on position and orientation): there
    the smallest singular value of the whole Jacobian too (``worst_sigma_full``). With
    ``keep``, the wearer's clearance at q and its worst case over the same postures."""
    target_h = default_target(mount) if target_h is None else np.asarray(target_h, dtype=float)
    prob = _Problem(arm, mount, target_h, margin=0.0)
    lim = arm.limits
    rows = prob.rows

    def measure(qx: FloatArray) -> tuple[float, float, float]:
        jac = arm.jacobian(qx)
        margin = float(np.min(np.minimum(qx - lim.lower, lim.upper - qx)))
        return _sigma_min(jac[:3])[0], _sigma_min(jac[rows])[0], margin

    q = np.asarray(q, dtype=float)
    s3, s5, margin = measure(q)
    worst = [s3, s5, margin]
    clear = math.nan if keep is None else keep.smallest(q)
    worst_clear = clear
    for axis in range(3):
        for sign in (-1.0, 1.0):
            d = np.zeros(3)
            d[axis] = sign * excursion
            target_b = mount.r_hb.T @ (target_h - d - mount.p_hb)
            qd = prob.reach(q, target_b, iters=30)
            worst = [min(a, b) for a, b in zip(worst, measure(qd), strict=True)]
            worst_clear = worst_clear if keep is None else min(worst_clear, keep.smallest(qd))
    full = math.nan
    if rotation > 0.0:
        full = math.inf
        for qd in _turned_postures(prob, q, rotation):
            worst = [min(a, b) for a, b in zip(worst, measure(qd), strict=True)]
            full = min(full, float(np.linalg.svd(arm.jacobian(qd), compute_uv=False)[-1]))
            worst_clear = worst_clear if keep is None else min(worst_clear, keep.smallest(qd))
    return PostureReport(
        q.copy(), target_h, s3, s5, worst[0], worst[1], margin, worst[2], excursion,
        clearance=clear, rotation=rotation, worst_sigma_full=full, worst_clearance=worst_clear,
    )  # fmt: skip


def _turned_postures(prob: _Problem, q: FloatArray, rotation: float) -> list[FloatArray]:
    """The postures holding the EE's pose at ``q`` in the world while the torso turns
    ±``rotation`` (rad) about each axis of Σ_H through its origin: the EE's pose in the turned
    Σ_H is R_dᵀ (p, R) of its pose in Σ_H (Σ_B at the mount), reached by damped least squares
    on position and orientation from ``q``, within the joints' box."""
    arm, mount, ws = prob.arm, prob.mount, prob.ws
    arm.update(q, ws)
    p_h = mount.p_hb + mount.r_hb @ ws.p
    r_h = mount.r_hb @ ws.rot
    out = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            turn = np.zeros(3)
            turn[axis] = sign * rotation
            r_d = quat_to_matrix(quat_from_rotvec(turn))
            p_b = mount.r_hb.T @ (r_d.T @ p_h - mount.p_hb)
            r_b = mount.r_hb.T @ r_d.T @ r_h
            out.append(dls_ik(arm, ws, q, p_b, prob.bounds, target_r=r_b, iters=60))
    return out


def _score(rep: PostureReport) -> float:
    """A posture's worth for compensation: the worst case over the excursion of σ(J_Mv), half
    of σ(J_MR), and a little of the joint-limit margin; with a rotation excursion, also the
    whole Jacobian's σ over it (m/rad: the orientation's conditioning counts as the
    position's)."""
    full = 0.0 if math.isnan(rep.worst_sigma_full) else rep.worst_sigma_full
    return (rep.worst_sigma_position + 0.5 * rep.worst_sigma_rjm + 0.02 * rep.worst_limit_margin
            + full)  # fmt: skip


def _better(other: PostureReport, best: PostureReport) -> bool:
    """True when ``other`` (at a searched target) is a better working posture than ``best``
    (at the default one): it keeps its joints off their limits where ``best`` keeps them on
    them (and is not poorly conditioned) — a joint at its limit at homing saturates at the
    first sway (5.5 mm on FR3's random3d, issue 36) — or it scores higher."""
    if best.margin_used <= 0.0 < other.margin_used and not other.poorly_conditioned:
        return True
    return _score(other) > _score(best)


def _search_at(
    arm: ArmModel,
    mount: Mount,
    target_h: FloatArray,
    margins: tuple[float, ...],
    starts: int,
    rng: np.random.Generator,
    initial: FloatArray | None,
    excursion: float,
    criterion: str,
    budget: _Budget,
    rotation: float = 0.0,
) -> PostureReport | None:
    """The best posture at ``target_h`` at the first of ``margins`` any start reaches it
    within (``initial`` first, then ``starts`` random ones; three times as many more at the
    last margin if none reached it), or None; ``rotation``: the
    torso's rotation excursion (rad) of :func:`posture_report`."""
    for i, margin in enumerate(margins):
        prob = _Problem(arm, mount, target_h, margin)
        guesses = [] if initial is None else [np.clip(np.asarray(initial, float), *prob.bounds)]
        guesses += [rng.uniform(prob.lo, prob.hi) for _ in range(starts)]
        extra = 3 * starts if i == len(margins) - 1 else 0
        best: PostureReport | None = None
        best_score = -math.inf
        found: list[FloatArray] = []
        k = 0
        while k < len(guesses) and budget.spend():
            guess = guesses[k]
            k += 1
            if k == len(guesses) and best is None and extra > 0:
                guesses += [rng.uniform(prob.lo, prob.hi) for _ in range(extra)]
                extra = 0
            q = prob.solve(guess)
            if q is None or any(np.allclose(q, other, atol=1e-3) for other in found):
                continue
            found.append(q)
            rep = posture_report(arm, mount, q, target_h, excursion, rotation)
            score = -prob.cost_and_grad(q)[0] if criterion == "nominal" else _score(rep)
            if score > best_score:
                best, best_score = rep, score
        if best is not None:
            return replace(best, margin_used=margin)
    return None


def _margins(margin: float) -> tuple[float, ...]:
    return (margin, *(m for m in MARGINS if m < margin))


def find_posture(
    arm: ArmModel,
    mount: Mount,
    target_h: FloatArray | None = None,
    *,
    starts: int = 8,
    seed: int = 0,
    margin: float = 0.6,
    excursion: float = 0.10,
    rotation: float = 0.0,
    initial: FloatArray | None = None,
    criterion: str = "worst_case",
    max_solves: int = MAX_SOLVES,
    time_cap: float = TIME_CAP,
    keep: Constraint | None = None,
) -> PostureReport:
    """The working configuration (see the module docstring) and its report.

    ``initial`` (e.g. a known good posture) is tried first, then ``starts`` seeded random
    starts; among the solutions the one with the best worst case over the excursion wins
    (``criterion="nominal"``: the lowest cost at q0 alone, sracomp 0.1's choice). Joints are
    kept ``margin`` from their limits if any start can be, else the next of :data:`MARGINS`.
    With ``target_h`` None (the default target) an unreachable or poorly conditioned default
    makes the target searched too (:func:`search_target`). At most ``max_solves`` local solves
    and ``time_cap`` seconds. With ``keep`` (the wearer's clearance,
    :class:`sracomp.body.keep_clear.KeepClear`) the search is :func:`clear_posture`'s instead
    (``starts``, ``initial``, ``criterion`` and the budget do not apply there).

    Raises:
        RobotModelError: if no start reaches the target (nor, for the default target, any
            target searched) within the joint limits, or (with ``keep``) none keeps even the
            smallest clearance tried.
    """
    search = dict(starts=starts, seed=seed, margin=margin, excursion=excursion,
                  rotation=rotation, initial=initial, criterion=criterion,
                  max_solves=max_solves, time_cap=time_cap)  # fmt: skip
    if keep is not None:
        return clear_posture(arm, mount, keep, target_h, margin=margin, excursion=excursion,
                             rotation=rotation, seed=seed)  # fmt: skip
    return _find_posture(arm, mount, target_h, **search)  # type: ignore[arg-type]


def clear_posture(
    arm: ArmModel,
    mount: Mount,
    keep: Constraint,
    target_h: FloatArray | None = None,
    *,
    margin: float = 0.6,
    excursion: float = 0.10,
    rotation: float = 0.0,
    seed: int = 0,
) -> PostureReport:
    """The working posture that keeps the links the joints move ``keep.clearance`` (m) from
    the wearer over the torso excursion, not only where it starts (issue 37).

    Damped least squares from :data:`CLEAR_STARTS` seeded random starts per target, within
    the joints' box :data:`LEAST_MARGIN` from their limits, onto ``target_h`` or, when it is
    None, the default target and every one of :func:`target_candidates` (``outside``: away
    from the head too); each posture judged by :func:`posture_report` with ``keep``: its worst
    clearance over the excursion (and the rotations, with ``rotation``). The largest worst
    case wins, up to the clearance asked; among the postures within :data:`CLEAR_TOLERANCE`
    of it, the one keeping the largest of ``margin``'s ladder (:data:`MARGINS`) from the
    limits, then the best worst-case conditioning (:func:`_score`). No local optimisation
    follows: SLSQP on the conditioning with the clearance at q0 as a constraint (sracomp
    before this) ends on the constraint, and the excursion then takes the links nearer (the
    Gen3 lite: 54 mm at q0, 45 mm on the presets).

    Raises:
        RobotModelError: no posture keeps even :data:`LEAST_CLEARANCE` of the clearance.
    """
    default = target_h is None
    first = default_target(mount) if default else np.asarray(target_h, dtype=float)
    targets = [first]
    lo, hi = arm.limits.search_box()
    shell = ReachShell.of(arm, np.clip(np.zeros(arm.n), lo, hi))
    if default:
        targets += [t for t in target_candidates(mount, shell, outside=True)
                    if not np.allclose(t, first)]  # fmt: skip
    else:  # a target out of reach is said as such, not as a clearance kept
        prob = _Problem(arm, mount, first, 0.0)
        if shell.margin(prob.target_b)[0] < 0.0:
            raise _unreachable(arm, first, prob, shell, False, True, 0)
    asked = keep.clearance
    least = LEAST_CLEARANCE * asked
    rng = np.random.default_rng(seed)
    found: list[PostureReport] = []
    closest: tuple[float, FloatArray | None] = (-math.inf, None)  # the best of the rest
    for target in targets:
        prob = _Problem(arm, mount, target, LEAST_MARGIN)
        for _ in range(CLEAR_STARTS):
            q = prob.reached(rng.uniform(prob.lo, prob.hi))
            if q is None:
                continue
            kept = keep.smallest(q)
            if kept >= least:
                rep = posture_report(arm, mount, q, target, excursion, rotation, keep)
                used = max(m for m in _margins(margin) if rep.limit_margin >= m)
                found.append(replace(rep, margin_used=used))
            elif kept > closest[0]:
                closest = (kept, q)
    best_w = max((r.worst_clearance for r in found), default=-math.inf)
    if best_w < least:
        raise _no_clear_posture(arm, keep, least, asked, closest[1])
    floor = min(asked, best_w) - CLEAR_TOLERANCE
    best = max((r for r in found if r.worst_clearance >= floor),
               key=lambda r: (r.margin_used, _score(r)))  # fmt: skip
    return replace(best, note=_clear_note(arm, best, first, default, asked, margin, found))


def _no_clear_posture(arm: ArmModel, keep: Constraint, least: float, asked: float,
                      q: FloatArray | None) -> RobotModelError:  # fmt: skip
    """:func:`clear_posture`'s refusal, naming the pair that binds at the best posture reached
    (``q``; None: none reached) — a link near the shoulder support at every posture is the
    arm's own base on it, which moving the mount does not change (the support ends at the
    arm's base wherever it is)."""
    text = (f"no posture of {arm.name} keeps the links its joints move even {least:g} m from "
            f"the wearer's head, neck, trunk and shoulder support ({asked:g} m asked)")  # fmt: skip
    fix = "lower --clearance (0: none), give --target or move the mount"
    if q is not None:
        d, link, capsule = keep.nearest(q)
        text += f": at best {link} is {1000.0 * d:.0f} mm from the {capsule}"
        if capsule == "shoulder support":
            fix = ("the support ends at the arm's base, so no mount moves that link off it: "
                   "this arm does not fit the shoulder support as modelled (docs/body.md); "
                   "--clearance 0 runs it without the wearer's body")
    return RobotModelError(f"{text}; {fix}")


def _clear_note(arm: ArmModel, best: PostureReport, first: FloatArray, default: bool,
                asked: float, margin: float, found: list[PostureReport]) -> str:  # fmt: skip
    """:func:`clear_posture`'s note: the clearance it kept when less than asked, the target
    it moved to, the joint margin when less than asked."""
    notes = []
    if best.worst_clearance < asked:
        kept = math.floor(best.worst_clearance * 1000.0) / 1000.0
        notes.append(f"no posture of {arm.name} keeps the links its joints move {asked:g} m from "
                     f"the wearer's head, neck, trunk and shoulder support over the ±"
                     f"{best.excursion:g} m torso excursion: kept {kept:.3f} m")  # fmt: skip
    if default and not np.allclose(best.target_h, first):
        at_first = [r.worst_clearance for r in found if np.allclose(r.target_h, first)]
        why = (f"keeps at most {max(at_first):.3f} m" if at_first
               else "is not reached with the links clear of the wearer")  # fmt: skip
        notes.append(f"the default target {np.round(first, 3).tolist()} m {why}: chose target "
                     f"{np.round(best.target_h, 3).tolist()} m (torso frame; joints "
                     f"{best.margin_used:g} rad from their limits, worst σ_min(J_Mv) "
                     f"{best.worst_sigma_position:.3f} m/rad)")  # fmt: skip
    if best.margin_used < margin:
        notes.append(f"joints kept {best.margin_used:g} rad from their limits ({margin:g} asked)")
    return "; ".join(notes)


def _find_posture(
    arm: ArmModel,
    mount: Mount,
    target_h: FloatArray | None,
    *,
    starts: int,
    seed: int,
    margin: float,
    excursion: float,
    rotation: float,
    initial: FloatArray | None,
    criterion: str,
    max_solves: int,
    time_cap: float,
) -> PostureReport:
    """:func:`find_posture` without a clearance."""
    default = target_h is None
    target_h = default_target(mount) if default else np.asarray(target_h, dtype=float)
    prob = _Problem(arm, mount, target_h, 0.0)
    budget = _Budget(max_solves, time_cap)
    rng = np.random.default_rng(seed)
    shell = ReachShell.of(arm, np.clip(np.zeros(arm.n), prob.lo, prob.hi))
    reachable = shell.margin(prob.target_b)[0] >= 0.0
    within = reachable
    if reachable and default:
        # damped least squares from a few starts first (milliseconds): a default target that
        # none of them gets to within the limits is left to the target search, not to slow
        # failing optimisations
        probe = np.random.default_rng(seed + 1)
        within = any(prob.reached(probe.uniform(prob.lo, prob.hi)) is not None for _ in range(12))
    best = None
    if within:
        if default:  # the default target gets half the solves, the rest may search another
            budget.keep = max_solves - max_solves // 2
        best = _search_at(arm, mount, target_h, _margins(margin), starts, rng, initial,
                          excursion, criterion, budget, rotation)  # fmt: skip
        budget.keep = 0
    at_limit = best is None or best.margin_used <= 0.0
    if default and (at_limit or best.poorly_conditioned):
        other = search_target(arm, mount, margin=margin, excursion=excursion, seed=seed,
                              budget=budget, shell=shell, off_limits=at_limit,
                              rotation=rotation)  # fmt: skip
        if other is not None and (best is None or _better(other, best)):
            best = replace(other, note=_moved_target_note(arm, target_h, best, other,
                                                          reachable))  # fmt: skip
    if best is None:
        raise _unreachable(arm, target_h, prob, shell, reachable, budget.left > 0, max_solves)
    if best.margin_used < margin and not best.note:
        best = replace(
            best,
            note=f"no posture of {arm.name} keeps its joints {margin:g} rad from their limits "
            f"at this target: kept {best.margin_used:g} rad",
        )
    return best


def _moved_target_note(arm: ArmModel, target_h: FloatArray, best: PostureReport | None,
                       other: PostureReport, reachable: bool) -> str:  # fmt: skip
    """Why the default target was moved, and where to."""
    why = (
        "is out of its reach" if not reachable
        else "cannot be reached within its joint limits" if best is None
        else f"is poorly conditioned (worst σ_min(J_Mv) {best.worst_sigma_position:.3f} m/rad)"
        if best.poorly_conditioned
        else "is reached only with a joint at its limit"
    )  # fmt: skip
    return (
        f"the default target {np.round(target_h, 3).tolist()} m {why} for "
        f"{arm.name}: chose target {np.round(other.target_h, 3).tolist()} m (torso "
        f"frame; joints {other.margin_used:g} rad from their limits, worst σ_min(J_Mv) "
        f"{other.worst_sigma_position:.3f} m/rad)"
    )


def _unreachable(
    arm: ArmModel,
    target_h: FloatArray,
    prob: _Problem,
    shell: ReachShell,
    reachable: bool,
    budget_left: bool,
    max_solves: int,
) -> RobotModelError:
    """The one-line error of a target no posture reaches: out of reach, or within reach but
    not within the joint limits (the search's budget said, if it ran out)."""
    target = np.round(target_h, 3).tolist()
    if not reachable:
        dist = float(np.linalg.norm(prob.target_b - shell.centre))
        return RobotModelError(
            f"arm {arm.name!r} cannot reach {target} m in the torso "
            f"frame: it is {dist:.2f} m from the arm's shoulder, which reaches "
            f"{shell.r_min:.2f}–{shell.r_max:.2f} m; give a reachable --target x,y,z (torso "
            "frame, m) or move the mount with --mount-offset"
        )
    spent = "" if budget_left else f" (search ended after {max_solves} local solves)"
    return RobotModelError(
        f"arm {arm.name!r} cannot place its EE at {target} m in the "
        f"torso frame within its joint limits{spent}: give a reachable --target x,y,z "
        "(torso frame, m), move the mount with --mount-offset, or give --q0"
    )


def target_candidates(mount: Mount, shell: ReachShell | None = None,
                      outside: bool = False) -> list[FloatArray]:  # fmt: skip
    """Targets in Σ_H (m) to search: 0.25–0.48 m in front of T8, half-way to the midline or
    in front of the shoulder (``outside``: also 1.5 and 2 times as far out as the shoulder,
    away from the head), 0.15 m below to 0.25 m above T8 (an arm whose joints cannot reach
    down from the shoulder works above it); outside :data:`TORSO_BOX` and, given the arm's
    reach ``shell`` (in Σ_B), 2 cm inside it."""
    out = []
    sides = (0.5, 1.0, 1.5, 2.0) if outside else (0.5, 1.0)
    for x in (0.25, 0.32, 0.40, 0.48):
        for y in (f * float(mount.p_hb[1]) for f in sides):
            for z in (-0.15, -0.05, 0.05, 0.15, 0.25):
                t = np.array([x, y, z])
                if torso_contains(t):
                    continue
                if shell is not None and shell.margin(mount.r_hb.T @ (t - mount.p_hb))[0] < 0.02:
                    continue
                out.append(t)
    return out


def search_target(
    arm: ArmModel,
    mount: Mount,
    *,
    margin: float = 0.6,
    excursion: float = 0.10,
    seed: int = 0,
    keep: int = 3,
    starts: int = 3,
    budget: _Budget | None = None,
    shell: ReachShell | None = None,
    off_limits: bool = False,
    rotation: float = 0.0,
) -> PostureReport | None:
    """The target in front of the chest (:func:`target_candidates`) whose posture has the best
    worst case over the torso excursion, and that posture (None: none reached).

    Each candidate is ranked by the worst case of the posture damped least squares reaches
    from the middle of the joints' box (cheap: no optimisation); the ``keep`` best are searched
    in full (:func:`find_posture`'s local solves, ``starts`` each, within ``budget``).
    ``off_limits``: the default target was reached only with a joint at its limit, so
    candidates whose joints stay off their limits come first: in the ranking, those whose
    damped-least-squares posture keeps :data:`LEAST_MARGIN`; in the choice, those whose
    search kept a margin.
    """
    budget = budget or _Budget(MAX_SOLVES, TIME_CAP)
    prob = _Problem(arm, mount, default_target(mount), 0.0)
    centre = 0.5 * (prob.lo + prob.hi)
    shell = shell or ReachShell.of(arm, centre)
    ranked = []
    for target in target_candidates(mount, shell):
        target_b = mount.r_hb.T @ (target - mount.p_hb)
        for start in (centre, np.clip(np.zeros(arm.n), prob.lo, prob.hi)):
            q = prob.reached(start, target_b)
            if q is not None:
                rep = posture_report(arm, mount, q, target, excursion, rotation)
                first = off_limits and rep.limit_margin >= LEAST_MARGIN
                ranked.append((first, _score(rep), len(ranked), target))
                break
    ranked.sort(key=lambda item: (not item[0], -item[1], item[2]))
    rng = np.random.default_rng(seed)
    best: PostureReport | None = None
    for *_, target in ranked[:keep]:
        rep = _search_at(arm, mount, target, _margins(margin), starts, rng, None, excursion,
                         "worst_case", budget, rotation)  # fmt: skip
        if rep is not None and (best is None or _rank(rep, off_limits) > _rank(best, off_limits)):
            best = rep
    return best


def _rank(rep: PostureReport, off_limits: bool) -> tuple[bool, float]:
    """:func:`search_target`'s choice: a posture off the joints' limits first (when asked),
    then the higher score."""
    return (off_limits and rep.margin_used > 0.0, _score(rep))


def suggest_target(
    arm: ArmModel, mount: Mount, starts: int = 3
) -> tuple[FloatArray, PostureReport] | None:
    """:func:`search_target`'s target in Σ_H (m) and its posture (None: none reached)."""
    rep = search_target(arm, mount, starts=starts)
    return None if rep is None else (rep.target_h, rep)


def working_configuration(
    arm: ArmModel,
    mount: Mount,
    target_h: FloatArray | None = None,
    **kwargs: object,
) -> FloatArray:
    """Joint positions q0 (rad) of :func:`find_posture` (no cache; see
    :mod:`sracomp.io.posture_cache` for the cached one)."""
    return find_posture(arm, mount, target_h, **kwargs).q  # type: ignore[arg-type]

"""Can the arm reach where the wearer's motion asks its EE to be?

To hold its EE at the home point p_E* (Σ_I) while the torso moves, the arm must put the EE at

    p_E^B(t) = R_B^I(t)ᵀ (p_E* − p_B^I(t)),   with (p_B^I, R_B^I) = torso(t) ∘ mount,

in its base frame. The arm's position workspace is approximated by a shell around its shoulder
(the origin of the second controlled joint, where the upper arm pivots; the first for a 1-DoF
arm): the smallest and largest distances of the EE from that point over joint positions sampled
uniformly within the limits. A target farther than the outer radius or nearer than the inner one
cannot be reached by any posture; the *margin* is the distance to the nearer of the two (m,
negative outside). The shell is an outer bound of the true workspace, so "in reach" is
necessary, not sufficient — but a walk of metres, or a squat deeper than the arm is long, is
named for what it is.

The EE must also keep its *orientation* in Σ_I, which a turning trunk asks of the wrist: a
take whose trunk turns 80° may keep the EE's position within the shell and still be out of
reach. :func:`pose_out_of_reach` solves the pose IK (position and orientation, within the joint
limits: damped least squares within the bounds, :func:`sracomp.kinematics.ik.dls_ik`,
warm-started from the previous check's solution, at most
:data:`POSE_CHECKS` samples of the take) and marks the samples it cannot meet within 5 mm and
5°; :func:`reach_report` combines both checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.ik import dls_ik
from sracomp.kinematics.mount import Mount
from sracomp.spatial import FloatArray, quat_to_matrix, rotation_angle_between


@dataclass(frozen=True)
class ReachShell:
    """The arm's position workspace as a shell ``r_min ≤ |p − centre| ≤ r_max`` in Σ_B (m)."""

    centre: FloatArray
    r_min: float
    r_max: float

    @classmethod
    def of(cls, arm: ArmModel, q_ref: FloatArray, samples: int = 3000, seed: int = 0) -> ReachShell:
        """Sample ``samples`` joint positions within the limits (continuous joints over one
        turn) and measure the EE's distances from the shoulder at ``q_ref``."""
        rng = np.random.default_rng(seed)
        lo = np.where(np.isfinite(arm.limits.lower), arm.limits.lower, -math.pi)
        hi = np.where(np.isfinite(arm.limits.upper), arm.limits.upper, math.pi)
        origins = arm.joint_origins(q_ref)
        centre = origins[1] if arm.n > 1 else origins[0]
        ws = arm.workspace()
        dist = np.empty(samples)
        for k, q in enumerate(rng.uniform(lo, hi, size=(samples, arm.n))):
            arm.update_pose(q, ws)
            dist[k] = np.linalg.norm(ws.p - centre)
        return cls(centre.copy(), float(dist.min()), float(dist.max()))

    def margin(self, points_b: FloatArray) -> FloatArray:
        """Distance (m) of each point (N, 3, Σ_B) inside the shell; negative outside."""
        d = np.linalg.norm(np.atleast_2d(points_b) - self.centre, axis=1)
        return np.minimum(self.r_max - d, d - self.r_min)


def ee_targets_in_base(
    mount: Mount, torso_p: FloatArray, torso_q: FloatArray, ee_home: FloatArray
) -> FloatArray:
    """Where the EE must be in Σ_B (N, 3; m) to stay at ``ee_home`` (Σ_I) for each torso pose
    (positions (N, 3) in Σ_I, quaternions (N, 4) w, x, y, z): ``R_B^Iᵀ (p_E − p_B)`` with
    ``p_B = p_H + R_H^I p_HB`` and ``R_B^I = R_H^I R_HB`` (:meth:`Mount.base_in_world`, for all
    rows at once, :data:`TARGET_CHUNK` rows at a time: a long take's rotation matrices are not
    all held at once)."""
    torso_p = np.asarray(torso_p, dtype=float).reshape(-1, 3)
    torso_q = np.asarray(torso_q, dtype=float).reshape(-1, 4)
    ee_home = np.asarray(ee_home, dtype=float)
    out = np.empty_like(torso_p)
    for k in range(0, len(torso_p), TARGET_CHUNK):
        rows = slice(k, k + TARGET_CHUNK)
        r_h = np.moveaxis(quat_to_matrix(torso_q[rows].T), -1, 0)
        p_b, r_b = mount.base_in_world(torso_p[rows], r_h)  # (n, 3), (n, 3, 3)
        out[rows] = np.einsum("nji,nj->ni", r_b, ee_home - p_b)
    return out


#: Torso poses per chunk of :func:`ee_targets_in_base`.
TARGET_CHUNK = 16_384


@dataclass(frozen=True)
class ReachReport:
    """How much of a motion the arm could follow."""

    fraction_out: float  # of the samples checked
    first_out_t: float | None  # s, time of the first sample out of reach
    worst_margin: float  # m (negative: that far out of reach)
    max_excursion: float  # m, farthest torso position from home
    r_max: float  # m, the arm's outer reach from its shoulder
    #: of the samples in reach: where no posture also holds the EE's orientation (5°)
    fraction_orientation_out: float = 0.0
    #: per checked sample: True where the EE target was within the workspace
    in_reach: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool), repr=False)

    def as_dict(self) -> dict[str, float | None]:
        """For metrics.json (lengths in m, times in s)."""
        return {
            "fraction_out_of_reach": self.fraction_out,
            "first_out_of_reach_s": self.first_out_t,
            "worst_workspace_margin_m": self.worst_margin,
            "max_torso_excursion_m": self.max_excursion,
            "arm_reach_m": self.r_max,
            "fraction_orientation_out_of_reach": self.fraction_orientation_out,
        }

    def warning(self) -> str | None:
        """One line for the user, or None when the whole motion stays in reach (position and
        orientation)."""
        if self.fraction_out <= 0.0:
            if self.fraction_orientation_out <= 0.0:
                return None
            return (
                f"warning: the EE's orientation cannot be held "
                f"{100 * self.fraction_orientation_out:.1f} % of the time: the trunk turns "
                "beyond what the wrist can follow within its joint limits (the position is held "
                "first, as the controller's hierarchy does)"
            )
        where = (
            f"the EE would have to be {-self.worst_margin:.2f} m beyond the workspace (reach "
            f"{self.r_max:.2f} m)"
            if self.worst_margin < 0.0
            else "no posture within the joint limits puts the EE there"
        )
        return (
            f"warning: the motion is out of the arm's reach {100 * self.fraction_out:.1f} % of "
            f"the time (from t = {self.first_out_t:.2f} s): the torso goes "
            f"{self.max_excursion:.2f} m from home, {where}; no controller can compensate there"
        )


#: Most samples of a take the pose IK checks; tolerances of a reachable pose (m, rad).
POSE_CHECKS = 80
POSE_TOL = (0.005, math.radians(5.0))
POSE_RESTARTS = 4
POSITION_WEIGHT = 100.0
#: Damped least-squares iterations per start of the pose check.
POSE_ITERS = 60


def pose_out_of_reach(
    arm: ArmModel,
    mount: Mount,
    q_start: FloatArray,
    torso_p: FloatArray,
    torso_q: FloatArray,
    ee_p: FloatArray,
    ee_r: FloatArray,
) -> tuple[np.ndarray, np.ndarray]:
    """Per torso pose (N; positions m, quaternions w, x, y, z, Σ_I): whether joints within the
    limits can put the EE at ``ee_p`` (m, Σ_I) — (position out of reach) — and, where they
    can, also turn it to ``ee_r`` (3×3, Σ_I) — (orientation out of reach), with the tolerances
    :data:`POSE_TOL`. Position first, as the controller's hierarchy has it: the damped least
    squares (:func:`~sracomp.kinematics.ik.dls_ik`, :data:`POSE_ITERS` steps per start) weighs the
    position error :data:`POSITION_WEIGHT` times the orientation's. Checked at
    :data:`POSE_CHECKS` evenly spaced samples (the others take the nearest check's answer),
    each solved from the previous solution, then from the homing posture and
    :data:`POSE_RESTARTS` seeded random ones."""
    n = len(torso_p)
    if n == 0:
        return np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
    idx = np.unique(np.linspace(0, n - 1, min(n, POSE_CHECKS)).round().astype(int))
    lo = np.where(np.isfinite(arm.limits.lower), arm.limits.lower, -np.inf)
    hi = np.where(np.isfinite(arm.limits.upper), arm.limits.upper, np.inf)
    ws = arm.workspace()
    q = home = np.clip(np.asarray(q_start, dtype=np.float64), lo, hi)
    lo_s, hi_s = arm.limits.search_box()  # restarts: the joints' real ranges
    rng = np.random.default_rng(0)
    pos_bad = np.ones(len(idx), dtype=bool)
    rot_bad = np.ones(len(idx), dtype=bool)
    for k, i in enumerate(idx):
        p_b, r_b = mount.base_in_world(torso_p[i], quat_to_matrix(torso_q[i]))
        want_p, want_r = r_b.T @ (ee_p - p_b), r_b.T @ ee_r

        def meets(x: FloatArray, want_p: FloatArray = want_p,
                  want_r: FloatArray = want_r) -> tuple[bool, bool]:  # fmt: skip
            arm.update_pose(x, ws)
            p_ok = bool(np.linalg.norm(ws.p - want_p) <= POSE_TOL[0])
            return p_ok, p_ok and rotation_angle_between(ws.rot, want_r) <= POSE_TOL[1]
        # a local solver: a continuation can end on a joint limit that another posture avoids
        for start in (q, home, *rng.uniform(lo_s, hi_s, size=(POSE_RESTARTS, len(q)))):
            sol = dls_ik(arm, ws, start, want_p, (lo, hi), target_r=want_r,
                         position_weight=POSITION_WEIGHT, iters=POSE_ITERS)  # fmt: skip
            p_ok, r_ok = meets(sol)
            if not p_ok and pos_bad[k]:  # the position alone, as the hierarchy asks first
                sol = dls_ik(arm, ws, sol, want_p, (lo, hi), iters=POSE_ITERS)
                p_ok, r_ok = meets(sol)
            if p_ok and (pos_bad[k] or r_ok):
                pos_bad[k], rot_bad[k], q = False, not r_ok, sol
            if r_ok:
                break
    nearest = nearest_index(idx, n)
    return pos_bad[nearest], rot_bad[nearest]


def nearest_index(idx: np.ndarray, n: int) -> np.ndarray:
    """For each of ``0 … n−1`` the position in the sorted ``idx`` of its nearest entry (the
    lower one on a tie), in O(n log m) memory-light steps (not an n × m table)."""
    rows = np.arange(n)
    above = np.clip(np.searchsorted(idx, rows), 0, len(idx) - 1)
    below = np.clip(above - 1, 0, len(idx) - 1)
    return np.where(np.abs(idx[above] - rows) < np.abs(rows - idx[below]), above, below)


def reach_report(
    shell: ReachShell,
    mount: Mount,
    t: FloatArray,
    torso_p: FloatArray,
    torso_q: FloatArray,
    ee_home: FloatArray,
    torso_home: FloatArray,
    *,
    pose: tuple[ArmModel, FloatArray, FloatArray] | None = None,
) -> ReachReport:
    """Check the torso poses at times ``t`` against ``shell`` for the EE held at ``ee_home``;
    with ``pose`` = (arm, joints at homing, the EE's orientation at homing R_E^I) also the
    EE orientation (:func:`pose_out_of_reach`)."""
    margin = shell.margin(ee_targets_in_base(mount, torso_p, torso_q, ee_home))
    out = margin < 0.0
    turn_out = np.zeros_like(out)
    if pose is not None:
        arm, q_home, ee_r = pose
        pos_bad, rot_bad = pose_out_of_reach(arm, mount, q_home, torso_p, torso_q, ee_home, ee_r)
        out = out | pos_bad
        turn_out = rot_bad & ~out
    return ReachReport(
        fraction_out=float(np.mean(out)) if len(out) else 0.0,
        first_out_t=float(t[np.argmax(out)]) if np.any(out) else None,
        worst_margin=float(np.min(margin)) if len(margin) else math.inf,
        max_excursion=float(np.max(np.linalg.norm(torso_p - torso_home, axis=1))),
        r_max=shell.r_max,
        in_reach=~out,
        fraction_orientation_out=float(np.mean(turn_out)) if len(out) else 0.0,
    )

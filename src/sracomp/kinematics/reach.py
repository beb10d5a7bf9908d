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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial import FloatArray, quat_to_matrix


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
    (positions (N, 3) in Σ_I, quaternions (N, 4) w, x, y, z)."""
    out = np.empty((len(torso_p), 3))
    for k, (p, q) in enumerate(zip(torso_p, torso_q, strict=True)):
        p_b, r_b = mount.base_in_world(p, quat_to_matrix(q))
        out[k] = r_b.T @ (ee_home - p_b)
    return out


@dataclass(frozen=True)
class ReachReport:
    """How much of a motion the arm could follow."""

    fraction_out: float  # of the samples checked
    first_out_t: float | None  # s, time of the first sample out of reach
    worst_margin: float  # m (negative: that far out of reach)
    max_excursion: float  # m, farthest torso position from home
    r_max: float  # m, the arm's outer reach from its shoulder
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
        }

    def warning(self) -> str | None:
        """One line for the user, or None when the whole motion stays in reach."""
        if self.fraction_out <= 0.0:
            return None
        return (
            f"warning: the motion is out of the arm's reach {100 * self.fraction_out:.1f} % of "
            f"the time (from t = {self.first_out_t:.2f} s): the torso goes "
            f"{self.max_excursion:.2f} m from home, the EE would have to be "
            f"{-self.worst_margin:.2f} m beyond the workspace (reach {self.r_max:.2f} m); "
            "no controller can compensate there"
        )


def reach_report(
    shell: ReachShell,
    mount: Mount,
    t: FloatArray,
    torso_p: FloatArray,
    torso_q: FloatArray,
    ee_home: FloatArray,
    torso_home: FloatArray,
) -> ReachReport:
    """Check the torso poses at times ``t`` against ``shell`` for the EE held at ``ee_home``."""
    margin = shell.margin(ee_targets_in_base(mount, torso_p, torso_q, ee_home))
    out = margin < 0.0
    return ReachReport(
        fraction_out=float(np.mean(out)) if len(out) else 0.0,
        first_out_t=float(t[np.argmax(out)]) if np.any(out) else None,
        worst_margin=float(np.min(margin)) if len(margin) else math.inf,
        max_excursion=float(np.max(np.linalg.norm(torso_p - torso_home, axis=1))),
        r_max=shell.r_max,
        in_reach=~out,
    )

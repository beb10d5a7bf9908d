"""The default working configuration q0: EE in front of the chest, away from singularities.

The paper's Fig. 2 shows the arm moved from its calibration pose to a *local working position*
for an inspection task. sracomp's default is the configuration that

* puts the EE at ``target`` in Σ_H: by default 0.40 m in front of the torso frame origin (T8, in the
  chest), half-way between the shoulder and the sagittal plane, at T8 height;
* maximises the smallest singular value of the position Jacobian ``J_Mv`` (how fast the EE can
  move in its worst direction, which is what limits compensation under a joint speed limit), of
  the paper's reconstructed 5×6 Jacobian ``J_MR`` and of the full 6×6 Jacobian (angular rows
  scaled by 0.3 m), so that neither position nor orientation tasks start near a singularity
  (mid-range is no good criterion: the Gen3 lite's wrist is singular at J5 = 0);
* keeps every joint at least ``margin`` (0.6 rad, or a tenth of its range) from its limits and
  is pushed further away by a soft barrier, so that the presets' ±10 cm body motions do not
  drive a joint into its limit; and points the tool forward when it costs nothing.

Solved once per arm and mount with SciPy's SLSQP from a few seeded starts (damped least squares
first to reach the target); deterministic for a given seed.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from sracomp.errors import RobotModelError
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial import FloatArray


def default_target(mount: Mount) -> FloatArray:
    """EE target in Σ_H (m): 0.40 m forward, half-way to the midline, at torso-frame height."""
    return np.array([0.40, 0.5 * float(mount.p_hb[1]), 0.0])


def working_configuration(
    arm: ArmModel,
    mount: Mount,
    target_h: FloatArray | None = None,
    *,
    starts: int = 16,
    seed: int = 0,
    margin: float = 0.6,
) -> FloatArray:
    """Joint positions q0 (rad) placing the EE at ``target_h`` (m, in Σ_H), well conditioned.

    Raises:
        RobotModelError: if no start reaches the target within the joint limits less ``margin``.
    """
    target_h = default_target(mount) if target_h is None else np.asarray(target_h, dtype=float)
    target_b = mount.r_hb.T @ (target_h - mount.p_hb)
    forward_b = mount.r_hb.T @ np.array([1.0, 0.0, 0.0])
    ws = arm.workspace()
    lim = arm.limits
    lo = np.maximum(lim.lower, -math.pi)
    hi = np.minimum(lim.upper, math.pi)
    m = np.minimum(margin, 0.1 * (hi - lo))
    lo, hi = lo + m, hi - m
    rows5 = [0, 1, 2, 4, 5]
    scale6 = np.array([[1.0]] * 3 + [[0.3]] * 3)  # angular rows × 0.3 m: comparable units

    def cost(q: FloatArray) -> float:
        arm.update(q, ws)
        s3 = np.linalg.svd(ws.jac[:3], compute_uv=False)[-1]
        s5 = np.linalg.svd(ws.jac[rows5], compute_uv=False)[-1]
        pointing = 1.0 - float(ws.rot[:, 2] @ forward_b)
        s6 = np.linalg.svd(ws.jac * scale6, compute_uv=False)[-1]
        barrier = float(np.sum(np.exp(-np.minimum(q - lo, hi - q) / 0.3)))
        return -s3 - 0.5 * s5 - s6 + 0.05 * barrier + 0.1 * pointing

    def reach_error(q: FloatArray) -> FloatArray:
        arm.update(q, ws)
        return ws.p - target_b

    rng = np.random.default_rng(seed)
    best_q, best_cost = None, math.inf
    for _ in range(starts):
        q = rng.uniform(lo, hi)
        for _ in range(100):  # damped least squares towards the target
            e = -reach_error(q)
            if float(e @ e) < 1e-18:
                break
            jv = ws.jac[:3]
            q = np.clip(q + jv.T @ np.linalg.solve(jv @ jv.T + 1e-4 * np.eye(3), e), lo, hi)
        res = minimize(
            cost,
            q,
            method="SLSQP",
            bounds=list(zip(lo, hi, strict=True)),
            constraints=[{"type": "eq", "fun": reach_error}],
            options={"maxiter": 500},
        )
        if np.linalg.norm(reach_error(res.x)) < 1e-6 and res.fun < best_cost:
            best_q, best_cost = np.clip(res.x, lo, hi), float(res.fun)
    if best_q is None:
        raise RobotModelError(
            f"arm {arm.name!r} cannot place its EE at {np.round(target_h, 3).tolist()} m in the "
            "torso frame within its joint limits; give a working configuration with --q0"
        )
    return best_q

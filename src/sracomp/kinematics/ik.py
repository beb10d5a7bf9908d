"""Damped least squares inverse kinematics within joint bounds.

One solver for the two places that ask "can joints within the limits put the EE there?": the
posture search (position only, :mod:`sracomp.kinematics.posture`) and the reach check of a take
(position and orientation, :mod:`sracomp.kinematics.reach`). Written here rather than taken from
SciPy's ``least_squares``: importing ``scipy.optimize`` alone costs about 0.35 s, paid by every
``simulate`` / ``replay`` before its first step, and a bounded Gauss–Newton step with damping is
all these checks need (Pinocchio offers no bounded IK).

The step (Nakamura & Hanafusa's damped least squares) is
``Δq = J_wᵀ (J_w J_wᵀ + λ I)⁻¹ e_w`` with ``J_w = W J_M^B`` and ``e_w = W e``, where ``e`` is the
position error ``p* − p_E^B`` (m, Σ_B) and, when an orientation is asked for, the rotation
error ``log(R* R_E^Bᵀ)`` (rad, Σ_B: the rotation vector that turns the EE onto ``R*``, so that
``ω = J_ω q̇`` moves along it). A joint on a bound that the step would push further out is
left out of that step (an active set: the others move instead), and the new ``q`` is clipped to
the bounds. The damping adapts as in Levenberg–Marquardt: a step that lowers ``‖e_w‖²`` is
taken and λ divided by 3, one that does not is refused and λ multiplied by 4 — so a far start
does not jump between solution branches (``adaptive=False``: the plain fixed-λ step).
"""

from __future__ import annotations

import numpy as np

from sracomp.kinematics.arm import ArmModel, ArmWorkspace
from sracomp.spatial import FloatArray

#: Initial damping λ of the least-squares step (the weighted error's units squared).
DAMPING = 1e-4


def dls_ik(
    arm: ArmModel,
    ws: ArmWorkspace,
    q: FloatArray,
    target_p: FloatArray,
    bounds: tuple[FloatArray, FloatArray],
    *,
    target_r: FloatArray | None = None,
    position_weight: float = 1.0,
    iters: int = 100,
    tol: float = 1e-9,
    adaptive: bool = True,
) -> FloatArray:
    """Joints (rad) from ``q`` towards the EE at ``target_p`` (m, Σ_B) and, if given, turned to
    ``target_r`` (R_E^B, 3×3), every iterate within ``bounds`` (lower, upper; rad).

    The error is weighed ``position_weight`` for the position (m) against 1 for the
    orientation (rad). Stops after ``iters`` steps, when the weighted error's norm is below
    ``tol``, or when a step moves no joint by more than 1e-12 rad (a bound holds it). Returns
    the iterate with the least error (plain step: the last); ``ws`` holds its pose and
    Jacobian.

    ``adaptive=False``: the plain step — λ fixed at :data:`DAMPING`, every step taken and
    clipped, no active set — about twice as fast per solve; the posture search ranks many
    candidate targets with it (its shipped postures were searched so)."""
    import pinocchio as pin

    lo, hi = bounds
    rows = 3 if target_r is None else 6
    eye = np.eye(rows)
    tol2 = tol * tol
    lam = DAMPING

    def error(x: FloatArray) -> FloatArray:
        arm.update(x, ws)
        e = np.empty(rows)
        e[:3] = position_weight * (target_p - ws.p)
        if target_r is not None:
            e[3:] = pin.log3(target_r @ ws.rot.T)
        return e

    e = error(q)
    cost = float(e @ e)
    for _ in range(iters):
        if cost < tol2:
            break
        jac = ws.jac[:rows].copy()
        jac[:3] *= position_weight
        step = jac.T @ np.linalg.solve(jac @ jac.T + lam * eye, e)
        while adaptive:  # each pass holds at least one more joint: at most n passes
            held = ((q <= lo) & (step < 0.0)) | ((q >= hi) & (step > 0.0))
            if not held.any():
                break
            jac[:, held] = 0.0
            step = jac.T @ np.linalg.solve(jac @ jac.T + lam * eye, e)
        q_new = np.clip(q + step, lo, hi)
        if float(np.max(np.abs(q_new - q))) < 1e-12:
            break
        e_new = error(q_new)
        cost_new = float(e_new @ e_new)
        if not adaptive:
            q, e, cost = q_new, e_new, cost_new
        elif cost_new < cost:
            q, e, cost, lam = q_new, e_new, cost_new, max(lam / 3.0, 1e-9)
        else:
            lam *= 4.0
            arm.update(q, ws)
    return q

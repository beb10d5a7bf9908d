"""Strict hierarchical QP (``hqp``): position, then orientation, then posture, hard limits.

Each level is a convex QP in the joint velocities x = θ̇ (rad/s), solved with DAQP (a dual
active-set solver for small dense QPs) through its direct API, warm-started from the previous
step's solution of the same level:

1. ``min ½‖J_Mv x − b_v‖² + ½ε‖x‖²``, b_v = −v_B + K_P Δp_E (EE position);
2. ``min ½‖J_Mω x − b_ω‖² + ½ε‖x‖²`` s.t. ``J_Mv x = J_Mv x₁*``, b_ω = −ω_B + K_O Δε
   (EE orientation, keeping level 1's optimum);
3. ``min ½‖x − K_q (q_ref − q)‖²`` s.t. ``J_Mv x = J_Mv x₁*``, ``J_Mω x = J_Mω x₂*`` (stay near the
   working posture, away from the limits it was chosen to avoid);

and at every level ``lower ≤ x ≤ upper``: the joint speed limits and the position limits turned
into velocity bounds over the step (:func:`~sracomp.compensation.limits.velocity_bounds`) —
hard constraints, no clamping after the fact. ``J x*`` of a convex least-squares level is
unique, so fixing it keeps that level's optimum exactly. ε (1e-6 at level 1, 1e-9 at level 2)
keeps each Hessian positive definite near singularities.
If a level fails numerically (an equality barely compatible with the bounds), the previous
level's solution, which satisfies every constraint, is kept.
"""

from __future__ import annotations

import numpy as np

from sracomp.compensation.solvers import gain3
from sracomp.spatial import FloatArray

_PRIMAL_TOL = 1e-9


class HQP:
    """Three-level strict hierarchy with hard joint limits (see the module docstring).

    Args:
        k_p: EE position feedback gain K_P (1/s).
        k_o: EE orientation feedback gain K_O (1/s).
        posture_gain: K_q (1/s) of the posture level.
        regularization: ε of levels 1 and 2.
    """

    needs_target = False
    enforces_limits = True

    def __init__(
        self,
        k_p: float | tuple[float, float, float] = 5.0,
        k_o: float | tuple[float, float, float] = 2.0,
        posture_gain: float = 1.0,
        regularization: float = 1e-6,
    ) -> None:
        import daqp  # the QP solver is needed only by this method

        self._daqp = daqp
        self.k_p = gain3(k_p, "k_p")
        self.k_o = gain3(k_o, "k_o")
        self.posture_gain = float(posture_gain)
        self.regularization = float(regularization)
        self.name = "hqp"
        self._warm: list[FloatArray | None] = [None, None, None]
        self.levels_solved = 0  # how many levels succeeded at the last step
        self._sense: dict[int, np.ndarray] = {}

    def reset(self) -> None:
        """Drop the warm starts."""
        self._warm = [None, None, None]

    def __repr__(self) -> str:
        return (
            f"HQP(k_p={self.k_p.tolist()}, k_o={self.k_o.tolist()}, "
            f"posture_gain={self.posture_gain}, regularization={self.regularization})"
        )

    def _solve(
        self,
        level: int,
        hess: FloatArray,
        grad: FloatArray,
        eq: FloatArray,
        rhs: FloatArray,
        lower: FloatArray,
        upper: FloatArray,
    ) -> FloatArray | None:
        n, m = hess.shape[0], eq.shape[0]
        sense = self._sense.get(m)
        if sense is None or sense.shape[0] != n + m:
            sense = np.zeros(n + m, dtype=np.int32)
            sense[n:] = 5  # equality rows
            self._sense[m] = sense
        bu = np.concatenate((upper, rhs))
        bl = np.concatenate((lower, rhs))
        kwargs = {"primal_tol": _PRIMAL_TOL}
        warm = self._warm[level]
        if warm is not None:
            kwargs["primal_start"] = warm
        x, _, flag, _ = self._daqp.solve(hess, grad, eq, bu, bl, sense.copy(), **kwargs)
        if flag < 1 or not np.all(np.isfinite(x)):
            self._warm[level] = None
            return None
        self._warm[level] = x
        return x

    def solve(self, task: np.record) -> FloatArray:
        """Joint velocities (rad/s) within ``task.lower``/``task.upper``."""
        jac, n = task.jac, task.jac.shape[1]
        jv, jw = jac[:3], jac[3:]
        lower, upper = task.lower, task.upper
        eye = self.regularization * np.eye(n)
        b_v = -task.v_b + self.k_p * task.dp_e
        b_w = self.k_o * task.d_eps - task.w_b

        x1 = self._solve(
            0, jv.T @ jv + eye, -jv.T @ b_v, np.zeros((0, n)), np.zeros(0), lower, upper
        )
        if x1 is None:  # cannot happen with consistent bounds; stay put rather than guess
            self.levels_solved = 0
            return np.clip(np.zeros(n), lower, upper)
        # Level 1's equality already fixes the directions ε was needed for; a much smaller ε
        # keeps level 2's own optimum essentially unbiased.
        x2 = self._solve(1, jw.T @ jw + 1e-3 * eye, -jw.T @ b_w, jv, jv @ x1, lower, upper)
        if x2 is None:
            self.levels_solved = 1
            return np.clip(x1, lower, upper)
        x_post = self.posture_gain * (task.q_ref - task.q) if task.q_ref.size else np.zeros(n)
        x3 = self._solve(2, np.eye(n), -x_post, jac, jac @ x2, lower, upper)
        if x3 is None:
            self.levels_solved = 2
            return np.clip(x2, lower, upper)
        self.levels_solved = 3
        # DAQP meets the box only to its primal tolerance; a collapsed box (a joint at its
        # limit) can leave ~1e-7 rad/s outside, so the result is clipped onto the hard bounds.
        return np.clip(x3, lower, upper)

"""The compensation problem as the solvers see it, and the paper's NBM and RJM (Section III-C).

The task record (:func:`sracomp.compensation.state.task`) holds one step's inputs, everything in
the arm base frame Σ_B; the step fills it in place. NBM and RJM are kernels here (the one
implementation, called by the control step); the strict hierarchical QP
(:mod:`~sracomp.compensation.hqp`) and Pink (:mod:`~sracomp.compensation.pink_ik`) read the same
task record.
"""

from __future__ import annotations

import math

import numpy as np

from sracomp.compensation.linalg import njit, pinv_apply, svd_rows
from sracomp.errors import ConfigError
from sracomp.spatial import FloatArray

AXES = ("x", "y", "z")
SOLVER_CODES = {"none": 0, "nbm": 1, "rjm": 2, "hqp": 3, "pink": 3}


def gain3(value: float | tuple[float, float, float], label: str) -> FloatArray:
    """A feedback gain as 3 values (one per axis), finite and >= 0."""
    g = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()
    if not np.all(np.isfinite(g)) or np.any(g < 0.0):
        raise ConfigError(f"{label} must be finite and >= 0, got {value}")
    return g


def rjm_rows(release: str) -> tuple[int, ...]:
    """Rows of J_M kept by RJM when the orientation axis ``release`` is released."""
    kept = tuple(3 + i for i, a in enumerate(AXES) if a != release)
    return (0, 1, 2, *kept)


@njit
def nbm_solve(task, pinv, sigma0, nu, damping, k_p, k_o, feedback, out, sw):
    """NBM: ``θ̇ = J_Mv† (−v_B [+ K_P Δp_E]) + N ξ₀``, ``ξ₀ = J_Mω† (K_O Δε − ω_B)``,
    ``N = E − J_Mv⁺ J_Mv`` with the Moore–Penrose J_Mv⁺ (the paper's NBM equations; its NBM
    has no position feedback, ``feedback`` 0). The pseudo-inverses are ``pinv`` (0 SVF, 1 DLS,
    2 MP, Section IV-C)."""
    jac = task.jac
    n = jac.shape[1]
    for i in range(3):
        sw.rhs[i] = -task.v_b[i] + (k_p[i] * task.dp_e[i] if feedback == 1 else 0.0)
    pinv_apply(jac, 3, n, sw.rhs, pinv, sigma0, nu, damping, out, sw.u, sw.s, sw.v)
    for r in range(3):
        for k in range(n):
            sw.wrows[r, k] = jac[3 + r, k]
        sw.rhs[r] = k_o[r] * task.d_eps[r] - task.w_b[r]
    pinv_apply(sw.wrows, 3, n, sw.rhs, pinv, sigma0, nu, damping, sw.xi0, sw.u, sw.s, sw.v)
    for r in range(3):  # N ξ0 = ξ0 − J⁺ (J ξ0)
        acc = 0.0
        for k in range(n):
            acc += jac[r, k] * sw.xi0[k]
        sw.jx[r] = acc
    pinv_apply(jac, 3, n, sw.jx, 2, sigma0, nu, damping, sw.back, sw.u, sw.s, sw.v)
    for k in range(n):
        out[k] = out[k] + (sw.xi0[k] - sw.back[k])


@njit
def rjm_solve(task, rows, pinv, sigma0, nu, damping, k_p, k_o, out, sw):
    """RJM: ``θ̇ = J_MR† [−v_B + K_P Δp_E; K_O,a Δε_a − ω_B,a; K_O,b Δε_b − ω_B,b]`` with the
    paper's 5×n reconstructed Jacobian J_MR = the rows ``rows`` of J_M (the linear rows and the
    two angular rows other than the released axis)."""
    jac = task.jac
    n = jac.shape[1]
    for r in range(5):
        for k in range(n):
            sw.s_rows[r, k] = jac[rows[r], k]
    for i in range(3):
        sw.rhs[i] = -task.v_b[i] + k_p[i] * task.dp_e[i]
    for r in range(3, 5):
        ax = rows[r] - 3
        sw.rhs[r] = k_o[ax] * task.d_eps[ax] - task.w_b[ax]
    pinv_apply(sw.s_rows, 5, n, sw.rhs, pinv, sigma0, nu, damping, out, sw.u, sw.s, sw.v)


@njit
def choose_release(jac, rows, chosen, margin, sw):
    """RJM with ``release = auto``: release the orientation axis whose removal leaves the best
    conditioned J_MR (largest smallest singular value), switching only when another axis is
    better by ``margin`` (hysteresis). Rewrites ``rows`` and returns the released axis."""
    n = jac.shape[1]
    current = 0
    for a in range(3):
        if rows[3] != 3 + a and rows[4] != 3 + a:
            current = a
    sig = sw.sig3
    for a in range(3):
        r = 0
        for src in range(6):
            if src == 3 + a:
                continue
            for k in range(n):
                sw.s_rows[r, k] = jac[src, k]
            r += 1
        svd_rows(sw.s_rows, 5, n, sw.u, sw.s, sw.v)
        smin = math.inf
        for i in range(5):
            smin = min(smin, sw.s[i])
        sig[a] = smin
    best = 0
    for a in range(1, 3):
        if sig[a] > sig[best]:
            best = a
    if not chosen or sig[best] > margin * sig[current]:
        current = best
    r = 3
    for a in range(3):
        if a != current:
            rows[r] = 3 + a
            r += 1
    return current

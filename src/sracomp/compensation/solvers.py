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

from sracomp.compensation import options
from sracomp.compensation.codes import AXES
from sracomp.compensation.linalg import pinv_apply, svd_rows
from sracomp.errors import ConfigError
from sracomp.spatial import FloatArray
from sracomp.spatial.kernels import njit


def gain3(value: float | tuple[float, float, float], label: str) -> FloatArray:
    """A feedback gain as 3 values (one per axis), finite and >= 0 (checked here for the
    solvers built outside a ControllerConfig, which checks its own gains)."""
    g = options.gain3(value)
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


@njit
def _solve_kkt(kkt, rhs, m, sol):
    """Solve the m×m system ``kkt sol = rhs`` in place by Gaussian elimination with partial
    pivoting (kkt and rhs are overwritten); a pivot below 1e-14 leaves its unknown at 0."""
    for col in range(m):
        piv = col
        best = abs(kkt[col, col])
        for r in range(col + 1, m):
            if abs(kkt[r, col]) > best:
                best, piv = abs(kkt[r, col]), r
        if piv != col:
            for c in range(m):
                kkt[col, c], kkt[piv, c] = kkt[piv, c], kkt[col, c]
            rhs[col], rhs[piv] = rhs[piv], rhs[col]
        if best < 1e-14:
            continue
        for r in range(col + 1, m):
            f = kkt[r, col] / kkt[col, col]
            if f != 0.0:
                for c in range(col, m):
                    kkt[r, c] -= f * kkt[col, c]
                rhs[r] -= f * rhs[col]
    for col in range(m - 1, -1, -1):
        if abs(kkt[col, col]) < 1e-14:
            sol[col] = 0.0
            continue
        acc = rhs[col]
        for c in range(col + 1, m):
            acc -= kkt[col, c] * sol[c]
        sol[col] = acc / kkt[col, col]


@njit
def box_qp(h, g, e_mat, me, lo, hi, x, sw):
    """``min ½ xᵀ h x + gᵀ x`` s.t. ``e_mat[:me] x = e_mat[:me] x₀`` and ``lo ≤ x ≤ hi``, from a
    feasible ``x`` (= x₀, overwritten with the optimum): a primal active-set method on the box
    (Nocedal & Wright, Alg. 16.3) with the equalities always active. ``h`` positive definite.
    Returns the number of iterations."""
    n = x.shape[0]
    fixed = sw.fixed
    for i in range(n):
        fixed[i] = -1 if x[i] <= lo[i] else (1 if x[i] >= hi[i] else 0)
    kkt, rhs, sol, grad = sw.kkt, sw.kkt_rhs, sw.kkt_sol, sw.grad
    # After an unblocked full step x is the working set's minimiser by construction (N&W
    # §16.5), and the step's ν are its equality multipliers; the next step is then skipped
    # rather than re-solved: with ε-flat H its round-off (~1e-10) would never pass 1e-12.
    at_min = False
    for it in range(4 * n + 8):
        for i in range(n):  # gradient of the objective at x
            acc = g[i]
            for j in range(n):
                acc += h[i, j] * x[j]
            grad[i] = acc
        # equality-constrained step on the free variables: [H_FF E_Fᵀ; E_F −δI] [p; ν] = [−∇_F; 0]
        nf = 0
        for i in range(n):
            if fixed[i] == 0:
                sw.free[nf] = i
                nf += 1
        step = 0.0
        if not at_min:
            m = nf + me
            for r in range(m):
                rhs[r] = 0.0
                for c in range(m):
                    kkt[r, c] = 0.0
            for a in range(nf):
                i = sw.free[a]
                rhs[a] = -grad[i]
                for b in range(nf):
                    kkt[a, b] = h[i, sw.free[b]]
                for k in range(me):
                    kkt[a, nf + k] = e_mat[k, i]
                    kkt[nf + k, a] = e_mat[k, i]
            for k in range(me):
                kkt[nf + k, nf + k] = -1e-12
            _solve_kkt(kkt, rhs, m, sol)
            for a in range(nf):
                step = max(step, abs(sol[a]))
        if step < 1e-12:
            # optimal on this working set: release the fixed variable whose multiplier has
            # the wrong sign (the objective would fall moving it off its bound), if any
            worst, which = 1e-10, -1
            for i in range(n):
                if fixed[i] == 0:
                    continue
                lag = grad[i]
                for k in range(me):
                    lag += e_mat[k, i] * sol[nf + k]
                viol = -lag if fixed[i] < 0 else lag
                if viol > worst:
                    worst, which = viol, i
            if which < 0:
                return it
            fixed[which] = 0
            at_min = False
            continue
        alpha, block = 1.0, -1
        for a in range(nf):
            i, p = sw.free[a], sol[a]
            if p < 0.0 and lo[i] - x[i] > alpha * p:
                alpha, block = (lo[i] - x[i]) / p, i
            elif p > 0.0 and hi[i] - x[i] < alpha * p:
                alpha, block = (hi[i] - x[i]) / p, i
        for a in range(nf):
            x[sw.free[a]] += alpha * sol[a]
        if block >= 0:
            fixed[block] = -1 if sol_sign(sol, sw.free, nf, block) < 0.0 else 1
            x[block] = lo[block] if fixed[block] < 0 else hi[block]
        at_min = block < 0
    return 4 * n + 8


@njit
def sol_sign(sol, free, nf, i):
    """The step's component for variable ``i`` (a free one)."""
    for a in range(nf):
        if free[a] == i:
            return sol[a]
    return 0.0


@njit
def _ls_level(task, first, eps, me, out, sw):
    """One level of :func:`bounded_solve`: ``min ‖J_r x − b‖² + ε‖x‖²`` within the bounds, J_r
    the three Jacobian rows from ``first`` (0: linear, 3: angular) and b their entries of
    ``sw.rhs``, keeping ``e_mat[:me] x`` (the rows above, ``me`` = 3 at level 2) as it is; from
    the feasible ``out``, overwritten with the optimum."""
    jac = task.jac
    n = jac.shape[1]
    h, g = sw.h, sw.g
    for i in range(n):
        acc = 0.0
        for r in range(first, first + 3):
            acc -= jac[r, i] * sw.rhs[r]
        g[i] = acc
        for j in range(n):
            acc = 0.0
            for r in range(first, first + 3):
                acc += jac[r, i] * jac[r, j]
            h[i, j] = acc + (eps if i == j else 0.0)
    box_qp(h, g, jac, me, task.lower, task.upper, out, sw)


@njit
def _position_level(task, k_fb, out, sw):
    """Level 1 of :func:`bounded_solve`: ``min ‖J_Mv x − b_v‖² + ε₁‖x‖²`` within the bounds,
    b_v = −v_B + k_fb Δp_E (``k_fb`` per axis, 1/s), into ``out``. Returns True if the bounds
    keep the position from its target: a joint ends on a bound and ``‖J_Mv x − b_v‖`` exceeds
    0.1 % of ``‖b_v‖`` + 1 µm/s (more than the ε₁ bias, ~ε₁/σ² of ``‖b_v‖``, away from
    singularities)."""
    jac = task.jac
    n = jac.shape[1]
    for i in range(3):
        sw.rhs[i] = -task.v_b[i] + k_fb[i] * task.dp_e[i]
    for i in range(n):
        out[i] = min(max(0.0, task.lower[i]), task.upper[i])
    _ls_level(task, 0, 1e-6, 0, out, sw)
    bound = False
    for i in range(n):
        bound = bound or sw.fixed[i] != 0
    if not bound:
        return False
    res = 0.0
    ref = 0.0
    for r in range(3):
        acc = -sw.rhs[r]
        for k in range(n):
            acc += jac[r, k] * out[k]
        res += acc * acc
        ref += sw.rhs[r] * sw.rhs[r]
    return res > 1e-6 * ref + 1e-12


@njit
def bounded_solve(task, rows, k_p, k_p_sat, k_o, held, out, sw):
    """The compensation task as a strict two-level least squares with the joint bounds as
    constraints (``solver = "bounded"``, ``ours``): level 1 the EE position,
    ``min ‖J_Mv x − b_v‖² + ε₁‖x‖²``, b_v = −v_B + K_P Δp_E; level 2 the EE orientation,
    ``min ‖J_Mω x − b_ω‖² + ε₂‖x‖²``, b_ω = K_O Δε − ω_B, keeping ``J_Mv x`` at level 1's
    optimum; both within ``lower ≤ x ≤ upper`` (ε₁ = 1e-6, ε₂ = 1e-9 keep each level strictly
    convex near singularities). Where the bounds bite, the EE velocity keeps its direction as
    far as the joints allow, instead of a per-joint clip bending it.

    Saturation (``k_p_sat`` < ``k_p``): where the bounds keep even the feed-forward −v_B
    alone out of reach (the torso moves faster than the joints can follow), level 1 aims at
    b_v = −v_B + K_P,sat Δp_E instead: while the motion itself cannot be cancelled, the
    accumulated error is to be closed over 1/K_P,sat rather than 1/K_P seconds, so the joints
    are not spent chasing it in directions they can hardly move the EE in. The order stays
    strict: level 2 keeps whichever level-1 optimum was taken. ``held`` (the caller's hold
    after a saturated step, ``k_p_saturated_hold``) takes K_P,sat whatever the check says: the
    check sees the acceleration window around the last command, so a saturated step's command
    can make the next step reachable and the full K_P's command the one after unreachable,
    and the gain, then the command, alternated every period. Returns whether this step's check
    found the motion out of reach. ``rows`` is unused (all three orientation axes are kept: the
    hierarchy, not a released axis, resolves the redundancy)."""
    saturated = False
    for i in range(3):
        if k_p_sat[i] < k_p[i]:
            saturated = True
    if saturated:  # is the motion alone out of reach? (level 1 with no feedback)
        for i in range(3):
            sw.jx[i] = 0.0
        n = out.shape[0]
        for k in range(n):  # ... of the speed and position bounds, not the acceleration's
            sw.lo_keep[k], sw.hi_keep[k] = task.lower[k], task.upper[k]
            task.lower[k], task.upper[k] = sw.lo_pv[k], sw.hi_pv[k]
        saturated = _position_level(task, sw.jx, out, sw)
        for k in range(n):
            task.lower[k], task.upper[k] = sw.lo_keep[k], sw.hi_keep[k]
    _position_level(task, k_p_sat if saturated or held else k_p, out, sw)
    for ax in range(3):  # level 2: the EE orientation
        sw.rhs[3 + ax] = k_o[ax] * task.d_eps[ax] - task.w_b[ax]
    _ls_level(task, 3, 1e-9, 3, out, sw)
    return saturated

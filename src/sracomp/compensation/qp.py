"""A small dense convex QP with general inequalities, for the control step (numba kernel).

``min ½ xᵀ H x + gᵀ x  s.t.  C x ≥ b`` with H positive definite, solved by the dual
active-set method of D. Goldfarb and A. Idnani, "A numerically stable dual method for solving
strictly convex quadratic programs", *Mathematical Programming* 27 (1983) 1–33: it starts
from the unconstrained minimum −H⁻¹g, adds the most violated constraint at a time (dropping an
active one whose multiplier would turn negative), and keeps the factor ``J = L⁻ᵀ Q`` with
``Jᵀ N = [R; 0]`` for the active normals N (Givens rotations on add and drop). Every iterate
after an add satisfies the constraints added so far; on return the solution is feasible to
``TOL`` or the problem is reported infeasible.

Why by hand: the step calls it inside its numba pipeline (the wearer's clearance, an n × n
problem with n ≤ 7 and a few tens of rows), where neither proxsuite nor daqp can be called;
the box-only active set of :func:`sracomp.compensation.solvers.box_qp` does not take general
rows. The tests check it against an independent solver (SciPy's SLSQP) on random problems.
"""

from __future__ import annotations

import math

from sracomp.spatial.kernels import njit

#: A constraint is met when ``c·x − b ≥ −TOL`` (its units: the rows', here m/s or rad/s).
TOL = 1e-10
#: Return codes of :func:`dual_qp`.
QP_OPTIMAL, QP_INFEASIBLE, QP_NOT_CONVEX, QP_ITERATIONS = 0, 1, 2, 3


@njit
def _factor(h, n, ws):
    """Cholesky H = L Lᵀ and ``ws.qp_j`` = L⁻ᵀ (upper triangular); False if H is not
    positive definite."""
    lo, j = ws.qp_l, ws.qp_j
    for i in range(n):
        for k in range(n):
            lo[i, k] = 0.0
        for k in range(i + 1):
            s = h[i, k]
            for m in range(k):
                s -= lo[i, m] * lo[k, m]
            if i == k:
                if s <= 1e-14:
                    return False
                lo[i, i] = math.sqrt(s)
            else:
                lo[i, k] = s / lo[k, k]
    for col in range(n):  # Y = L⁻¹ column by column (forward substitution); J = Yᵀ
        for i in range(n):
            s = 1.0 if i == col else 0.0
            for m in range(col, i):
                s -= lo[i, m] * j[col, m]
            j[col, i] = s / lo[i, i] if i >= col else 0.0
    return True


@njit
def _rotate_columns(j, a, b, c, s, n):
    """Columns a, b of ``j`` ← (c·j_a + s·j_b, −s·j_a + c·j_b)."""
    for row in range(n):
        x, y = j[row, a], j[row, b]
        j[row, a] = c * x + s * y
        j[row, b] = -s * x + c * y


@njit
def _drop(k, q, n, ws):
    """Remove active constraint ``k`` of ``q``: its column of R, its entries of the active
    list and of the multipliers (whose entry ``q`` is the candidate's), and restore R's
    triangle by Givens rotations (applied to J's columns too). Returns q − 1."""
    r, act, u = ws.qp_r, ws.qp_act, ws.qp_u
    for col in range(k, q - 1):
        act[col] = act[col + 1]
        for i in range(q):
            r[i, col] = r[i, col + 1]
    for col in range(k, q):
        u[col] = u[col + 1]
    for i in range(q):
        r[i, q - 1] = 0.0
    for col in range(k, q - 1):
        a, b = r[col, col], r[col + 1, col]
        hyp = math.hypot(a, b)
        if hyp == 0.0:
            continue
        c, s = a / hyp, b / hyp
        for m in range(col, q - 1):
            x, y = r[col, m], r[col + 1, m]
            r[col, m] = c * x + s * y
            r[col + 1, m] = -s * x + c * y
        r[col + 1, col] = 0.0
        _rotate_columns(ws.qp_j, col, col + 1, c, s, n)
    return q - 1


@njit
def _add(p, q, n, ws):
    """Make constraint ``p`` (its ``d = Jᵀ c_p`` in ``ws.qp_d``) active: rotate d's entries
    below q + 1 to zero (and J's columns with them), append d's first q + 1 as R's new
    column. Returns q + 1."""
    d, j = ws.qp_d, ws.qp_j
    for i in range(n - 1, q, -1):
        a, b = d[i - 1], d[i]
        hyp = math.hypot(a, b)
        if hyp == 0.0:
            continue
        c, s = a / hyp, b / hyp
        d[i - 1], d[i] = hyp, 0.0
        _rotate_columns(j, i - 1, i, c, s, n)
    for i in range(q + 1):
        ws.qp_r[i, q] = d[i]
    ws.qp_act[q] = p
    return q + 1


@njit
def _slack(c, b, i, x, n):
    acc = -b[i]
    for k in range(n):
        acc += c[i, k] * x[k]
    return acc


@njit
def dual_qp(h, g, c, b, m, x, ws):
    """``min ½ xᵀ h x + gᵀ x`` s.t. ``c[i]·x ≥ b[i]`` for i < ``m`` (Goldfarb–Idnani, see the
    module docstring) into ``x`` (n). ``ws`` holds the scratch: ``qp_l``, ``qp_j``, ``qp_r``
    (n × n), ``qp_act`` (n, int), ``qp_u`` (n + 1), ``qp_d``, ``qp_z``, ``qp_rr`` (n).
    Returns QP_OPTIMAL, QP_INFEASIBLE (``x``: the last iterate, meeting the constraints
    added so far), QP_NOT_CONVEX or QP_ITERATIONS."""
    n = x.shape[0]
    if not _factor(h, n, ws):
        return QP_NOT_CONVEX
    j, r, act, u = ws.qp_j, ws.qp_r, ws.qp_act, ws.qp_u
    d, z, rr = ws.qp_d, ws.qp_z, ws.qp_rr
    for i in range(n):  # x = −J Jᵀ g, the unconstrained minimum
        acc = 0.0
        for k in range(n):
            acc += j[k, i] * g[k]
        d[i] = acc
    for k in range(n):
        acc = 0.0
        for i in range(n):
            acc -= j[k, i] * d[i]
        x[k] = acc
        for i in range(n):
            r[k, i] = 0.0
    q = 0
    for _ in range(4 * (m + n) + 10):
        p = -1
        worst = -TOL
        for i in range(m):  # the most violated constraint, by its slack per unit normal
            active = False
            for a in range(q):
                active = active or act[a] == i
            if active:
                continue
            norm = 0.0
            for k in range(n):
                norm += c[i, k] * c[i, k]
            s = _slack(c, b, i, x, n)
            if s < -TOL and s / math.sqrt(max(norm, 1e-300)) < worst:
                worst, p = s / math.sqrt(max(norm, 1e-300)), i
        if p < 0:
            return QP_OPTIMAL
        u[q] = 0.0
        while True:  # step towards meeting constraint p
            for i in range(n):
                acc = 0.0
                for k in range(n):
                    acc += j[k, i] * c[p, k]
                d[i] = acc
            for k in range(n):  # primal direction z = J₂ d₂
                acc = 0.0
                for i in range(q, n):
                    acc += j[k, i] * d[i]
                z[k] = acc
            for i in range(q - 1, -1, -1):  # multipliers' direction r = R⁻¹ d₁
                acc = d[i]
                for k in range(i + 1, q):
                    acc -= r[i, k] * rr[k]
                rr[i] = acc / r[i, i]
            t1, drop = math.inf, -1  # partial step: an active multiplier reaches zero
            for a in range(q):
                if rr[a] > 1e-14 and u[a] / rr[a] < t1:
                    t1, drop = u[a] / rr[a], a
            zc = 0.0
            for k in range(n):
                zc += z[k] * c[p, k]
            t2 = -_slack(c, b, p, x, n) / zc if zc > 1e-14 else math.inf
            t = min(t1, t2)
            if t == math.inf:
                return QP_INFEASIBLE
            for a in range(q):
                u[a] -= t * rr[a]
            u[q] += t
            if t2 < math.inf:
                for k in range(n):
                    x[k] += t * z[k]
            if t2 <= t1:
                q = _add(p, q, n, ws)
                break
            q = _drop(drop, q, n, ws)
    return QP_ITERATIONS

"""Small dense linear algebra kernels of the control step (the quaternion kernels are in
:mod:`sracomp.spatial.kernels`).

Why by hand: the step runs on 3-, 5- and 6-element vectors and 3×3 matrices every 17 ms, where
numpy's per-call overhead (microseconds per call, dozens of calls) would dominate; written as
numba kernels over preallocated arrays they cost nanoseconds. They are *the* implementation —
the public pseudo-inverses (:mod:`sracomp.compensation.filtering`) and every other caller use
them, compiled or (``NUMBA_DISABLE_JIT=1``) as plain Python. Quaternions are (w, x, y, z).
"""

from __future__ import annotations

import math

from sracomp.compensation.codes import PINV_DLS, PINV_SVF
from sracomp.spatial.kernels import njit

#: Moore–Penrose cut-off: singular values below RCOND·σ_max are dropped.
RCOND = 1e-10


@njit
def svf_gain(s, sigma0, nu):
    """1 / f(σ) of singular value filtering (the paper's Section IV-C; Colomé & Torras 2014):
    ``f(σ) = (σ³ + υσ² + 2σ + 2σ₀) / (σ² + υσ + 2)``, so f(0) = σ₀ and f(σ) → σ for large σ."""
    return (s * s + nu * s + 2.0) / (s * s * s + nu * s * s + 2.0 * s + 2.0 * sigma0)


@njit
def pinv_gain(kind, s, smax, sigma0, nu, damping):
    """The gain of singular value ``s`` in the pseudo-inverse ``kind`` (0 SVF, 1 DLS
    σ/(σ²+λ²), 2 Moore–Penrose 1/σ above RCOND·σ_max)."""
    if kind == PINV_SVF:
        return svf_gain(s, sigma0, nu)
    if kind == PINV_DLS:
        return s / (s * s + damping * damping)
    return 1.0 / s if s > RCOND * smax else 0.0


@njit
def svd_rows(a, m, n, u, s, v):
    """One-sided Jacobi SVD of the first m rows of ``a`` (m ≤ n): a = U diag(s) Vᵀ.

    Fills u (m×m), s (m), v (n×m, columns the right singular vectors). Accurate to rounding,
    like LAPACK's, because it never forms a aᵀ.
    """
    for i in range(m):
        for k in range(n):
            v[k, i] = a[i, k]
        for j in range(m):
            u[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(40):
        off = 0.0
        for p in range(m - 1):
            for q in range(p + 1, m):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for k in range(n):
                    x = v[k, p]
                    y = v[k, q]
                    alpha += x * x
                    beta += y * y
                    gamma += x * y
                if gamma == 0.0 or alpha == 0.0 or beta == 0.0:
                    continue
                c0 = abs(gamma) / math.sqrt(alpha * beta)
                if c0 > off:
                    off = c0
                if c0 < 1e-16:
                    continue
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                sn = c * t
                for k in range(n):
                    x = v[k, p]
                    y = v[k, q]
                    v[k, p] = c * x - sn * y
                    v[k, q] = sn * x + c * y
                for k in range(m):
                    x = u[k, p]
                    y = u[k, q]
                    u[k, p] = c * x - sn * y
                    u[k, q] = sn * x + c * y
        if off < 1e-16:
            break
    for i in range(m):
        nrm = 0.0
        for k in range(n):
            nrm += v[k, i] * v[k, i]
        nrm = math.sqrt(nrm)
        s[i] = nrm
        if nrm > 0.0:
            for k in range(n):
                v[k, i] /= nrm


@njit
def pinv_apply(a, m, n, b, kind, sigma0, nu, damping, out, u, s, v):
    """out = A† b for the first m rows of ``a``; A† per ``kind`` (0 SVF, 1 DLS, 2 MP).

    All three from the SVD of A (left in u, s, v). Returns σ_min.
    """
    svd_rows(a, m, n, u, s, v)
    for k in range(n):
        out[k] = 0.0
    smax = 0.0
    smin = 1e300
    for i in range(m):
        smax = max(smax, s[i])
        smin = min(smin, s[i])
    for i in range(m):
        gain = pinv_gain(kind, s[i], smax, sigma0, nu, damping)
        ub = 0.0
        for j in range(m):
            ub += u[j, i] * b[j]
        ub *= gain
        for k in range(n):
            out[k] += ub * v[k, i]
    return smin


@njit
def mat3_vec(mat, off, x, out):
    """out = M x for a 3×3 matrix stored row-major at mat[off:off+9]."""
    for i in range(3):
        out[i] = mat[off + 3 * i] * x[0] + mat[off + 3 * i + 1] * x[1] + mat[off + 3 * i + 2] * x[2]


@njit
def mat3t_vec(mat, off, x, out):
    """out = Mᵀ x for a 3×3 matrix stored row-major at mat[off:off+9]."""
    for i in range(3):
        out[i] = mat[off + i] * x[0] + mat[off + 3 + i] * x[1] + mat[off + 6 + i] * x[2]

"""Compiled hot path of the controller for ``none``, ``nbm`` and ``rjm``.

Why by hand: the straightforward implementation (frames.py, filtering.py, solvers.py,
limits.py, estimation.py) spends 130–450 µs per step, almost all of it in numpy's per-call
overhead on 3-, 5- and 6-element arrays (dozens of calls, three SVDs, the IMM's einsums). Here
the whole step after Pinocchio's forward kinematics is one numba-compiled function: sample
checks; the torso estimator (finite differences, sample velocities, the constant-acceleration
Kalman filters or the IMM) and its prediction past the latency; the home refinement; the
Section IV-B frames, under P1 or with the torso rotation; the SVF / DLS / Moore–Penrose
pseudo-inverses by one-sided Jacobi SVD; NBM or RJM; the clamp and activation matrix; the
status bits. The maths is the reference modules' operation for operation;
``tests/test_fastpath.py`` checks that the two agree within 1e-12 over random configurations,
trajectories and settings.

The controller uses this path when numba is installed and the method is none/nbm/rjm with a
fixed released axis; ``hqp``, ``pink`` and ``rjm_release = "auto"`` run the reference
implementation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sracomp.spatial import FloatArray, matrix_to_quat, quat_normalize

try:  # numba is optional: without it the controller runs the reference implementation
    import numba

    _njit = numba.njit(cache=True, nogil=True)
except ImportError:  # pragma: no cover - exercised where numba is absent
    numba = None

    def _njit(f):  # type: ignore[no-untyped-def]
        return f


# Layout of the integer parameters.
I_METHOD, I_PINV, I_FEEDBACK, I_CLAMP, I_ESTIMATOR, I_N, I_ROOT = range(7)
I_ROWS = 7  # five row indices of J_MR follow
I_ROTATION, I_PREDICT, I_REFINE = 12, 13, 14
I_SIZE = 15
METHOD_CODES = {"none": 0, "nbm": 1, "rjm": 2}
PINV_CODES = {"svf": 0, "dls": 1, "mp": 2}
ESTIMATOR_CODES = {"fd": 0, "sample": 1, "kalman": 2, "imm": 3}
# Layout of the float parameters.
F_SIGMA0, F_NU, F_DAMPING, F_DT, F_HEADROOM, F_MAXSPEED, F_SINGULAR = range(7)
F_KP, F_KO = 7, 10
F_LATENCY, F_QPOS, F_RPOS, F_QROT, F_RROT, F_WALK, F_STAY, F_REF_TOL, F_REF_ROT = range(13, 22)
F_SIZE = 22
# Layout of the home/geometry array.
H_RI_H0, H_P_H0, H_P_E0, H_Q_E0, H_R_HB, H_R_ROOT, H_P_ROOT = 0, 9, 12, 15, 19, 28, 37
H_Q_H0, H_Q_HB, H_P_HB = 40, 44, 48
H_SIZE = 51
# Layout of the state array: the last accepted sample, the estimators' states, the home
# refinement's running sums, and the filters' scratch.
E_TLAST, E_PLAST = 0, 1  # controller: last accepted sample (s; m)
E_T, E_P, E_Q, E_V, E_W = 4, 5, 8, 12, 15  # fd / sample: time, pose and velocities
E_QREF = 18  # kalman / imm: orientation reference (w, x, y, z)
E_REFINING, E_HN, E_HSP, E_HSQ = 22, 23, 24, 27  # home refinement: flag, count, sums
K_X, K_P = 32, 50  # kalman: x (filter, state, axis), P (filter, 3, 3)
M_X, M_P, M_MU = 68, 104, 212  # imm: x (filter, mode, axis, state), P, mode probabilities
S_X, S_P = 224, 242  # imm scratch: one filter's x and P before mixing
E_SIZE = 296
# Status bits (the values of StepStatus).
NEAR_SINGULARITY, VELOCITY_LIMITED, AT_JOINT_LIMIT, JOINT_FROZEN = 1, 2, 4, 8
INVALID_INPUT, REJECTED_JUMP = 16, 32
_RCOND = 1e-10  # Moore–Penrose cut-off of filtering.mp_pinv


def available() -> bool:
    """True when numba is installed (the compiled path can run)."""
    return numba is not None


@_njit
def _svd_rows(a, m, n, u, s, v):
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


@_njit
def _pinv_apply(a, m, n, b, kind, sigma0, nu, damping, out, u, s, v):
    """out = A† b for the first m rows of ``a``; A† per ``kind`` (0 SVF, 1 DLS, 2 MP).

    All three from the SVD of A (left in u, s, v). Returns σ_min.
    """
    _svd_rows(a, m, n, u, s, v)
    for k in range(n):
        out[k] = 0.0
    smax = 0.0
    smin = 1e300
    for i in range(m):
        smax = max(smax, s[i])
        smin = min(smin, s[i])
    cutoff = _RCOND * smax
    for i in range(m):
        si = s[i]
        if kind == 0:  # SVF: 1 / f(σ)
            gain = 1.0 / (
                (si * si * si + nu * si * si + 2.0 * si + 2.0 * sigma0) / (si * si + nu * si + 2.0)
            )
        elif kind == 1:  # DLS: σ / (σ² + λ²)
            gain = si / (si * si + damping * damping)
        elif si > cutoff:  # Moore–Penrose
            gain = 1.0 / si
        else:
            gain = 0.0
        ub = 0.0
        for j in range(m):
            ub += u[j, i] * b[j]
        ub *= gain
        for k in range(n):
            out[k] += ub * v[k, i]
    return smin


@_njit
def _mat3_vec(mat, off, x, out):
    """out = M x for a 3×3 matrix stored row-major at mat[off:off+9]."""
    for i in range(3):
        out[i] = mat[off + 3 * i] * x[0] + mat[off + 3 * i + 1] * x[1] + mat[off + 3 * i + 2] * x[2]


@_njit
def _mat3t_vec(mat, off, x, out):
    """out = Mᵀ x for a 3×3 matrix stored row-major at mat[off:off+9]."""
    for i in range(3):
        out[i] = mat[off + i] * x[0] + mat[off + 3 + i] * x[1] + mat[off + 6 + i] * x[2]


@_njit
def _matrix_to_quat(r, out):
    """spatial.matrix_to_quat (Shepperd) into out, unit, w ≥ 0."""
    t = r[0, 0] + r[1, 1] + r[2, 2]
    if t > 0.0:
        s = math.sqrt(t + 1.0) * 2.0
        out[0] = 0.25 * s
        out[1] = (r[2, 1] - r[1, 2]) / s
        out[2] = (r[0, 2] - r[2, 0]) / s
        out[3] = (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2.0
        out[0] = (r[2, 1] - r[1, 2]) / s
        out[1] = 0.25 * s
        out[2] = (r[0, 1] + r[1, 0]) / s
        out[3] = (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2.0
        out[0] = (r[0, 2] - r[2, 0]) / s
        out[1] = (r[0, 1] + r[1, 0]) / s
        out[2] = 0.25 * s
        out[3] = (r[1, 2] + r[2, 1]) / s
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2.0
        out[0] = (r[1, 0] - r[0, 1]) / s
        out[1] = (r[0, 2] + r[2, 0]) / s
        out[2] = (r[1, 2] + r[2, 1]) / s
        out[3] = 0.25 * s
    nrm = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3])
    sign = -1.0 if out[0] < 0.0 else 1.0
    for i in range(4):
        out[i] = out[i] / nrm * sign


@_njit
def _qmul_conj(a, b, out):
    """out = a ⊗ b* (Hamilton product with the conjugate of b), quaternions (w, x, y, z)."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], -b[1], -b[2], -b[3]
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw


@_njit
def _qmul(a, b, out):
    """out = a ⊗ b, quaternions (w, x, y, z); out must not alias a or b."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw


@_njit
def _quat_log(q, out):
    """estimation.quat_log: rotation vector (rad) of a unit quaternion, shortest path."""
    sign = 1.0 if q[0] >= 0.0 else -1.0
    vx, vy, vz = sign * q[1], sign * q[2], sign * q[3]
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    k = 2.0 if s < 1e-12 else 2.0 * math.atan2(s, abs(q[0])) / s
    out[0] = k * vx
    out[1] = k * vy
    out[2] = k * vz


@_njit
def _normalize_quat(q):
    """spatial.quat_normalize in place: unit norm, w ≥ 0."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = -1.0 if q[0] / n < 0.0 else 1.0
    for i in range(4):
        q[i] = sign * (q[i] / n)


@_njit
def _rotate_by(q, rv, out, tmp):
    """estimation._rotate_by: out = exp(rv) ⊗ q, unit, w ≥ 0 (a world-frame increment)."""
    n = math.sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2])
    if n < 1e-15:
        tmp[0], tmp[1], tmp[2], tmp[3] = 1.0, 0.0, 0.0, 0.0
    else:
        h = 0.5 * n
        sh = math.sin(h)
        tmp[0] = math.cos(h)
        for i in range(3):
            tmp[i + 1] = sh * rv[i] / n
        _normalize_quat(tmp)
    _qmul(tmp, q, out)
    _normalize_quat(out)


@_njit
def _left_jacobian_apply(phi, x, out):
    """out = J_l(φ) x, the left Jacobian of SO(3) (estimation.left_jacobian)."""
    theta = math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    kx0 = phi[1] * x[2] - phi[2] * x[1]  # K x = φ × x
    kx1 = phi[2] * x[0] - phi[0] * x[2]
    kx2 = phi[0] * x[1] - phi[1] * x[0]
    if theta < 1e-6:
        out[0] = x[0] + 0.5 * kx0
        out[1] = x[1] + 0.5 * kx1
        out[2] = x[2] + 0.5 * kx2
        return
    a = (1.0 - math.cos(theta)) / theta**2
    b = (theta - math.sin(theta)) / theta**3
    kk0 = phi[1] * kx2 - phi[2] * kx1  # K² x = φ × (φ × x)
    kk1 = phi[2] * kx0 - phi[0] * kx2
    kk2 = phi[0] * kx1 - phi[1] * kx0
    out[0] = x[0] + a * kx0 + b * kk0
    out[1] = x[1] + a * kx1 + b * kk1
    out[2] = x[2] + a * kx2 + b * kk2


@_njit
def _quat_to_matrix(q, r):
    """spatial.quat_to_matrix into r (3×3)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r[0, 0] = 1 - 2 * (y * y + z * z)
    r[0, 1] = 2 * (x * y - w * z)
    r[0, 2] = 2 * (x * z + w * y)
    r[1, 0] = 2 * (x * y + w * z)
    r[1, 1] = 1 - 2 * (x * x + z * z)
    r[1, 2] = 2 * (y * z - w * x)
    r[2, 0] = 2 * (x * z - w * y)
    r[2, 1] = 2 * (y * z + w * x)
    r[2, 2] = 1 - 2 * (x * x + y * y)


@_njit
def _process_noise(q, dt, qm):
    """White-jerk process noise of the constant-acceleration model over dt (3×3)."""
    dt2 = dt * dt
    qm[0, 0] = q * (dt2 * dt2 * dt / 20.0)
    qm[0, 1] = q * (dt2 * dt2 / 8.0)
    qm[0, 2] = q * (dt2 * dt / 6.0)
    qm[1, 0] = q * (dt2 * dt2 / 8.0)
    qm[1, 1] = q * (dt2 * dt / 3.0)
    qm[1, 2] = q * (dt2 / 2.0)
    qm[2, 0] = q * (dt2 * dt / 6.0)
    qm[2, 1] = q * (dt2 / 2.0)
    qm[2, 2] = q * dt


@_njit
def _propagate_cov(p, dt, qm, out):
    """out = F P Fᵀ + Q for the constant-acceleration F over dt (out may alias p)."""
    h = 0.5 * dt * dt
    # F P: rows 0 = P0 + dt P1 + h P2, 1 = P1 + dt P2, 2 = P2
    a00 = p[0, 0] + dt * p[1, 0] + h * p[2, 0]
    a01 = p[0, 1] + dt * p[1, 1] + h * p[2, 1]
    a02 = p[0, 2] + dt * p[1, 2] + h * p[2, 2]
    a10 = p[1, 0] + dt * p[2, 0]
    a11 = p[1, 1] + dt * p[2, 1]
    a12 = p[1, 2] + dt * p[2, 2]
    a20, a21, a22 = p[2, 0], p[2, 1], p[2, 2]
    # (F P) Fᵀ: columns likewise
    out[0, 0] = a00 + dt * a01 + h * a02 + qm[0, 0]
    out[0, 1] = a01 + dt * a02 + qm[0, 1]
    out[0, 2] = a02 + qm[0, 2]
    out[1, 0] = a10 + dt * a11 + h * a12 + qm[1, 0]
    out[1, 1] = a11 + dt * a12 + qm[1, 1]
    out[1, 2] = a12 + qm[1, 2]
    out[2, 0] = a20 + dt * a21 + h * a22 + qm[2, 0]
    out[2, 1] = a21 + dt * a22 + qm[2, 1]
    out[2, 2] = a22 + qm[2, 2]


@_njit
def _correct_cov(p, g0, g1, g2):
    """P ← P − g P[0, :] after a scalar measurement of the value with gain g (3×3)."""
    r0, r1, r2 = p[0, 0], p[0, 1], p[0, 2]
    for i in range(3):
        g = g0 if i == 0 else (g1 if i == 1 else g2)
        p[i, 0] -= g * r0
        p[i, 1] -= g * r1
        p[i, 2] -= g * r2


@_njit
def _kalman_step(x, p, q, r2, z, dt, qm):
    """estimation._CaFilter.predict(dt) then correct(z): x (state, axis), P shared (3×3)."""
    dt2 = dt * dt
    for a in range(3):
        x[0, a] += dt * x[1, a] + 0.5 * dt2 * x[2, a]
        x[1, a] += dt * x[2, a]
    _process_noise(q, dt, qm)
    _propagate_cov(p, dt, qm, p)
    s = p[0, 0] + r2
    g0, g1, g2 = p[0, 0] / s, p[1, 0] / s, p[2, 0] / s
    for a in range(3):
        innov = z[a] - x[0, a]
        x[0, a] += g0 * innov
        x[1, a] += g1 * innov
        x[2, a] += g2 * innov
    _correct_cov(p, g0, g1, g2)


@_njit
def _imm_step(x, p, mu, stay, q, walk, r2, z, dt, x_old, p_old, qm):
    """estimation._ImmFilter.step: mix, predict each mode (static, CA), correct, re-weight.

    x (mode, axis, state), P (mode, axis, 3, 3), mu (mode, axis); x_old, p_old scratch.
    """
    for j in range(2):
        for a in range(3):
            for i in range(3):
                x_old[j, a, i] = x[j, a, i]
                for k in range(3):
                    p_old[j, a, i, k] = p[j, a, i, k]
    _process_noise(q, dt, qm)
    for a in range(3):
        c0 = stay * mu[0, a] + (1.0 - stay) * mu[1, a]  # predicted mode probabilities
        c1 = (1.0 - stay) * mu[0, a] + stay * mu[1, a]
        lik0 = 0.0
        lik1 = 0.0
        for j in range(2):
            cj = c0 if j == 0 else c1
            w0 = (stay if j == 0 else 1.0 - stay) * mu[0, a] / cj  # from mode 0 into j
            w1 = (1.0 - stay if j == 0 else stay) * mu[1, a] / cj
            m0 = w0 * x_old[0, a, 0] + w1 * x_old[1, a, 0]
            m1 = w0 * x_old[0, a, 1] + w1 * x_old[1, a, 1]
            m2 = w0 * x_old[0, a, 2] + w1 * x_old[1, a, 2]
            d00, d01, d02 = x_old[0, a, 0] - m0, x_old[0, a, 1] - m1, x_old[0, a, 2] - m2
            d10, d11, d12 = x_old[1, a, 0] - m0, x_old[1, a, 1] - m1, x_old[1, a, 2] - m2
            pj = p[j, a]  # the mixed covariance of mode j, then its prediction and correction
            for s_ in range(3):
                ds0 = d00 if s_ == 0 else (d01 if s_ == 1 else d02)
                ds1 = d10 if s_ == 0 else (d11 if s_ == 1 else d12)
                for t_ in range(3):
                    dt0 = d00 if t_ == 0 else (d01 if t_ == 1 else d02)
                    dt1 = d10 if t_ == 0 else (d11 if t_ == 1 else d12)
                    pj[s_, t_] = w0 * (p_old[0, a, s_, t_] + ds0 * dt0) + w1 * (
                        p_old[1, a, s_, t_] + ds1 * dt1
                    )
            if j == 0:  # static: the value random-walks, rate and acceleration are zero
                x[0, a, 0] = m0
                x[0, a, 1] = 0.0
                x[0, a, 2] = 0.0
                p00 = pj[0, 0] + walk * dt
                for s_ in range(3):
                    for t_ in range(3):
                        pj[s_, t_] = 0.0
                pj[0, 0] = p00
            else:
                h = 0.5 * dt * dt
                x[1, a, 0] = m0 + dt * m1 + h * m2
                x[1, a, 1] = m1 + dt * m2
                x[1, a, 2] = m2
                _propagate_cov(pj, dt, qm, pj)
            s = pj[0, 0] + r2
            g0, g1, g2 = pj[0, 0] / s, pj[1, 0] / s, pj[2, 0] / s
            innov = z[a] - x[j, a, 0]
            x[j, a, 0] += g0 * innov
            x[j, a, 1] += g1 * innov
            x[j, a, 2] += g2 * innov
            _correct_cov(pj, g0, g1, g2)
            lik = math.exp(-0.5 * innov * innov / s) / math.sqrt(2.0 * math.pi * s)
            if j == 0:
                lik0 = lik
            else:
                lik1 = lik
        post0 = c0 * lik0 + 1e-300
        post1 = c1 * lik1 + 1e-300
        tot = post0 + post1
        mu[0, a] = post0 / tot
        mu[1, a] = post1 / tot


@_njit
def _imm_estimate(x, mu, out):
    """Mode-weighted state (axis, state) of one IMM filter."""
    for a in range(3):
        for s_ in range(3):
            out[a, s_] = mu[0, a] * x[0, a, s_] + mu[1, a] * x[1, a, s_]


@_njit
def estimator_update(code, fp, est, t, p, qh, v, has_v, w, has_w, work):
    """The estimator's update with an accepted sample; False if it refuses it."""
    dt = t - est[E_T]
    if not dt > 0.0:
        return False
    tmp4 = work[56, 0:4]
    phi = work[57, 0:3]
    if code <= 1:  # fd / sample
        if code == 1 and not has_v:
            return False
        for i in range(3):
            est[E_V + i] = (p[i] - est[E_P + i]) / dt
        _qmul_conj(qh, est[E_Q : E_Q + 4], tmp4)
        _quat_log(tmp4, phi)
        for i in range(3):
            est[E_W + i] = phi[i] / dt
        for i in range(3):
            est[E_P + i] = p[i]
        for i in range(4):
            est[E_Q + i] = qh[i]
        est[E_T] = t
        if code == 1:
            for i in range(3):
                est[E_V + i] = v[i]
            if has_w:
                for i in range(3):
                    est[E_W + i] = w[i]
        return True
    qref = est[E_QREF : E_QREF + 4]
    qm = work[58:61, 0:3]
    _qmul_conj(qh, qref, tmp4)
    _quat_log(tmp4, phi)
    if code == 2:  # kalman
        kx = est[K_X : K_X + 18].reshape((2, 3, 3))
        kp = est[K_P : K_P + 18].reshape((2, 3, 3))
        _kalman_step(kx[0], kp[0], fp[F_QPOS], fp[F_RPOS] ** 2, p, dt, qm)
        _kalman_step(kx[1], kp[1], fp[F_QROT], fp[F_RROT] ** 2, phi, dt, qm)
        est[E_T] = t
        xr = kx[1]
        if xr[0, 0] ** 2 + xr[0, 1] ** 2 + xr[0, 2] ** 2 > 1.0:  # re-reference (_rebase)
            ph = work[61, 0:3]
            rate = work[62, 0:3]
            omega = work[63, 0:3]
            alpha = work[64, 0:3]
            for i in range(3):
                ph[i] = xr[0, i]
                rate[i] = xr[1, i]
            _left_jacobian_apply(ph, rate, omega)
            for i in range(3):
                rate[i] = xr[2, i]
            _left_jacobian_apply(ph, rate, alpha)
            q_new = work[65, 0:4]
            _rotate_by(qref, ph, q_new, tmp4)
            for i in range(4):
                qref[i] = q_new[i]
            for i in range(3):
                xr[0, i] = 0.0
                xr[1, i] = omega[i]
                xr[2, i] = alpha[i]
        return True
    mx = est[M_X : M_X + 36].reshape((2, 2, 3, 3))
    mp = est[M_P : M_P + 108].reshape((2, 2, 3, 3, 3))
    mmu = est[M_MU : M_MU + 12].reshape((2, 2, 3))
    sx = est[S_X : S_X + 18].reshape((2, 3, 3))
    sp = est[S_P : S_P + 54].reshape((2, 3, 3, 3))
    stay, walk = fp[F_STAY], fp[F_WALK]
    _imm_step(mx[0], mp[0], mmu[0], stay, fp[F_QPOS], walk, fp[F_RPOS] ** 2, p, dt, sx, sp, qm)
    _imm_step(mx[1], mp[1], mmu[1], stay, fp[F_QROT], walk, fp[F_RROT] ** 2, phi, dt, sx, sp, qm)
    est[E_T] = t
    xe = work[66:69, 0:3]
    _imm_estimate(mx[1], mmu[1], xe)
    if xe[0, 0] ** 2 + xe[1, 0] ** 2 + xe[2, 0] ** 2 > 1.0:  # re-reference
        ph = work[61, 0:3]
        for i in range(3):
            ph[i] = xe[i, 0]
        q_new = work[65, 0:4]
        _rotate_by(qref, ph, q_new, tmp4)
        for i in range(4):
            qref[i] = q_new[i]
        for j in range(2):
            for i in range(3):
                mx[1, j, i, 0] -= ph[i]
    return True


@_njit
def estimator_predict(code, est, h, out_p, out_q, out_v, out_w, work):
    """The estimate h s past the newest sample (the estimators' predict)."""
    tmp4 = work[56, 0:4]
    if code <= 1:  # constant-velocity extrapolation
        for i in range(3):
            out_p[i] = est[E_V + i] * h + est[E_P + i]
            out_v[i] = est[E_V + i]
            out_w[i] = est[E_W + i]
        if h == 0.0:
            for i in range(4):
                out_q[i] = est[E_Q + i]
        else:
            rv = work[61, 0:3]
            for i in range(3):
                rv[i] = est[E_W + i] * h
            _rotate_by(est[E_Q : E_Q + 4], rv, out_q, tmp4)
        return
    xs = work[66:69, 0:3]  # (axis, state) of the position, then of the rotation
    phi = work[61, 0:3]
    phidot = work[62, 0:3]
    for f in range(2):
        if code == 2:
            kx = est[K_X : K_X + 18].reshape((2, 3, 3))
            for a in range(3):
                for s_ in range(3):
                    xs[a, s_] = kx[f, s_, a]
        else:
            mx = est[M_X : M_X + 36].reshape((2, 2, 3, 3))
            mmu = est[M_MU : M_MU + 12].reshape((2, 2, 3))
            _imm_estimate(mx[f], mmu[f], xs)
        for a in range(3):
            val = xs[a, 0] + h * xs[a, 1] + 0.5 * h * h * xs[a, 2]
            rate = xs[a, 1] + h * xs[a, 2]
            if f == 0:
                out_p[a] = val
                out_v[a] = rate
            else:
                phi[a] = val
                phidot[a] = rate
    _rotate_by(est[E_QREF : E_QREF + 4], phi, out_q, tmp4)
    _left_jacobian_apply(phi, phidot, out_w)


@_njit
def _refine_home(fp, home, est, p, qh, work):
    """CompensationController._refine_home on the home array (see there)."""
    n_h = est[E_HN]
    sq = est[E_HSQ : E_HSQ + 4]
    dot = qh[0] * sq[0] + qh[1] * sq[1] + qh[2] * sq[2] + qh[3] * sq[3]
    sign = 1.0 if dot >= 0.0 else -1.0
    qs = work[65, 0:4]
    for i in range(4):
        qs[i] = sign * qh[i]
    tmp4 = work[56, 0:4]
    _qmul_conj(qs, home[H_Q_H0 : H_Q_H0 + 4], tmp4)
    vn = math.sqrt(tmp4[1] * tmp4[1] + tmp4[2] * tmp4[2] + tmp4[3] * tmp4[3])
    turned = 2.0 * math.atan2(vn, abs(tmp4[0]))
    d2 = 0.0
    for i in range(3):
        d = p[i] - est[E_HSP + i] / n_h
        d2 += d * d
    if math.sqrt(d2) > fp[F_REF_TOL] or turned > fp[F_REF_ROT]:
        est[E_REFINING] = 0.0
        return
    n_h += 1.0
    est[E_HN] = n_h
    for i in range(3):
        est[E_HSP + i] += p[i]
        home[H_P_H0 + i] = est[E_HSP + i] / n_h
    for i in range(4):
        sq[i] += qs[i]
    nq = math.sqrt(sq[0] * sq[0] + sq[1] * sq[1] + sq[2] * sq[2] + sq[3] * sq[3])
    for i in range(4):
        home[H_Q_H0 + i] = sq[i] / nq
    r = work[69:72, 0:3]
    _quat_to_matrix(home[H_Q_H0 : H_Q_H0 + 4], r)
    for i in range(3):
        for j in range(3):
            home[H_RI_H0 + 3 * i + j] = r[j, i]  # R_I^{H,t0} = R(q_mean)ᵀ


@_njit
def control_step(
    ip,
    fp,
    home,
    est,
    lim,
    activation,
    jac_raw,
    p_raw,
    rot_raw,
    t,
    p,
    qh,
    v,
    has_v,
    w,
    has_w,
    q,
    out,
    diag,
    work,
):
    """One controller step of none/NBM/RJM; see CompensationController.step.

    Writes the command into ``out`` (zero when halted), Δp_E (Σ_H,t0) into diag[0:3], Δε into
    diag[3:6], σ_min(J_Mv) into diag[6]; returns the status bits.
    """
    n = ip[I_N]
    for k in range(n):
        out[k] = 0.0
    # --- sample and joint checks (TorsoSample.is_valid and the controller's own)
    ok = math.isfinite(t)
    n2 = 0.0
    for i in range(3):
        ok = ok and math.isfinite(p[i])
    for i in range(4):
        ok = ok and math.isfinite(qh[i])
        n2 += qh[i] * qh[i]
    ok = ok and 0.98 < n2 < 1.02
    if has_v:
        for i in range(3):
            ok = ok and math.isfinite(v[i])
    if has_w:
        for i in range(3):
            ok = ok and math.isfinite(w[i])
    for k in range(n):
        ok = ok and math.isfinite(q[k])
    if not ok:
        return INVALID_INPUT
    dt_s = t - est[E_TLAST]
    if not dt_s > 0.0:
        return INVALID_INPUT
    dx = p[0] - est[E_PLAST]
    dy = p[1] - est[E_PLAST + 1]
    dz = p[2] - est[E_PLAST + 2]
    if math.sqrt(dx * dx + dy * dy + dz * dz) > fp[F_MAXSPEED] * dt_s:
        return REJECTED_JUMP
    code = ip[I_ESTIMATOR]
    if not estimator_update(code, fp, est, t, p, qh, v, has_v, w, has_w, work):
        return INVALID_INPUT
    for i in range(3):
        est[E_PLAST + i] = p[i]
    est[E_TLAST] = t
    if ip[I_REFINE] == 1 and est[E_REFINING] == 1.0:
        _refine_home(fp, home, est, p, qh, work)
    # --- the torso now (past the latency, with prediction) and its velocity over the period
    now_p = work[38, 0:3]
    now_q = work[39, 0:4]
    vel = work[0, 0:3]
    omg = work[40, 0:3]
    nxt_p = work[41, 0:3]
    nxt_q = work[42, 0:4]
    nxt_v = work[43, 0:3]
    dtc = fp[F_DT]
    if ip[I_PREDICT] == 1:
        horizon = fp[F_LATENCY]
        estimator_predict(code, est, horizon, now_p, now_q, vel, omg, work)
        estimator_predict(code, est, horizon + dtc, nxt_p, nxt_q, nxt_v, omg, work)
        for i in range(3):
            vel[i] = (nxt_p[i] - now_p[i]) / dtc
        tmp4 = work[56, 0:4]
        _qmul_conj(nxt_q, now_q, tmp4)
        _quat_log(tmp4, omg)
        for i in range(3):
            omg[i] = omg[i] / dtc
    else:
        estimator_predict(code, est, 0.0, now_p, now_q, vel, omg, work)
    # --- EE pose and Jacobian in Σ_B (the arm model's base transform, if any)
    jac = work[1:7, 0:n]
    p_e = work[7, 0:3]
    rot = work[8:11, 0:3]
    if ip[I_ROOT] == 1:
        for i in range(3):
            p_e[i] = p_raw[i]
            for j in range(3):
                rot[i, j] = rot_raw[i, j]
        for r in range(6):
            for k in range(n):
                jac[r, k] = jac_raw[r, k]
    else:
        tmp3 = work[11, 0:3]
        for i in range(3):
            tmp3[i] = p_raw[i] - home[H_P_ROOT + i]
        _mat3t_vec(home, H_R_ROOT, tmp3, p_e)
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += home[H_R_ROOT + 3 * k + i] * rot_raw[k, j]
                rot[i, j] = acc
        for blk in range(2):
            for i in range(3):
                for k in range(n):
                    acc = 0.0
                    for r in range(3):
                        acc += home[H_R_ROOT + 3 * r + i] * jac_raw[3 * blk + r, k]
                    jac[3 * blk + i, k] = acc
    # --- Section IV-B: Δp_E, Δε, and the base motion to cancel, in the task frame
    tmp = work[12, 0:3]
    dp_b = work[13, 0:3]
    for i in range(3):
        tmp[i] = home[H_P_H0 + i] - now_p[i]
    _mat3_vec(home, H_RI_H0, tmp, dp_b)  # Δp_H
    a3 = work[14, 0:3]
    b3 = work[15, 0:3]
    _mat3_vec(home, H_R_HB, home[H_P_E0 : H_P_E0 + 3], a3)
    _mat3_vec(home, H_R_HB, p_e, b3)  # R_HB p_E
    qe = work[16, 0:4]
    _matrix_to_quat(rot, qe)
    dq = work[17, 0:4]
    dp_task = work[18, 0:3]
    vb = work[19, 0:3]
    wb = work[37, 0:3]
    v0 = work[44, 0:3]
    if ip[I_ROTATION] == 0:  # P1: Δp_B = Δp_H, R_B^{H,t0} = R_HB
        for i in range(3):
            diag[i] = dp_b[i] + (a3[i] - b3[i])
        _qmul_conj(home[H_Q_E0 : H_Q_E0 + 4], qe, dq)
        sign = -1.0 if dq[0] < 0.0 else 1.0
        for i in range(3):
            diag[3 + i] = sign * dq[1 + i]
        _mat3t_vec(home, H_R_HB, diag[0:3], dp_task)
        _mat3_vec(home, H_RI_H0, vel, v0)
        _mat3t_vec(home, H_R_HB, v0, vb)
        for i in range(3):
            wb[i] = 0.0
    else:  # the full floating-base model
        r_h = work[45:48, 0:3]
        r_hk = work[48:51, 0:3]
        r_b0 = work[51:54, 0:3]
        _quat_to_matrix(now_q, r_h)
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += home[H_RI_H0 + 3 * i + k] * r_h[k, j]
                r_hk[i, j] = acc  # R_H,tk^{H,t0}
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += r_hk[i, k] * home[H_R_HB + 3 * k + j]
                r_b0[i, j] = acc  # R_B^{H,t0}
        for i in range(3):  # Δp_B = Δp_H + p_HB − R_H,tk^{H,t0} p_HB
            acc = 0.0
            for k in range(3):
                acc += r_hk[i, k] * home[H_P_HB + k]
            dp_b[i] = dp_b[i] + (home[H_P_HB + i] - acc)
        for i in range(3):  # Δp_BE = R_HB p_E,t0 − R_H,tk^{H,t0} R_HB p_E
            acc = 0.0
            for k in range(3):
                acc += r_hk[i, k] * b3[k]
            diag[i] = dp_b[i] + (a3[i] - acc)
        des = work[54, 0:4]
        cur = work[55, 0:4]
        q_hk = work[65, 0:4]
        tmp4 = work[56, 0:4]
        _qmul(home[H_Q_HB : H_Q_HB + 4], home[H_Q_E0 : H_Q_E0 + 4], des)
        _matrix_to_quat(r_hk, q_hk)
        _qmul(home[H_Q_HB : H_Q_HB + 4], qe, tmp4)
        _qmul(q_hk, tmp4, cur)
        _qmul_conj(des, cur, dq)
        sign = -1.0 if dq[0] < 0.0 else 1.0
        for i in range(3):
            tmp[i] = sign * dq[1 + i]
        for i in range(3):  # Δε in Σ_B, Δp_E in the task frame
            acc = 0.0
            acc2 = 0.0
            for k in range(3):
                acc += r_b0[k, i] * tmp[k]
                acc2 += r_b0[k, i] * diag[k]
            diag[3 + i] = acc
            dp_task[i] = acc2
        _mat3_vec(home, H_RI_H0, vel, v0)
        w0 = work[64, 0:3]
        _mat3_vec(home, H_RI_H0, omg, w0)
        lever = work[63, 0:3]
        for i in range(3):
            tmp[i] = home[H_P_HB + i] + b3[i]
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += r_hk[i, k] * tmp[k]
            lever[i] = acc  # p_HE in Σ_H,t0
        lin = work[62, 0:3]
        lin[0] = v0[0] + (w0[1] * lever[2] - w0[2] * lever[1])
        lin[1] = v0[1] + (w0[2] * lever[0] - w0[0] * lever[2])
        lin[2] = v0[2] + (w0[0] * lever[1] - w0[1] * lever[0])
        for i in range(3):
            acc = 0.0
            acc2 = 0.0
            for k in range(3):
                acc += r_b0[k, i] * lin[k]
                acc2 += r_b0[k, i] * w0[k]
            vb[i] = acc
            wb[i] = acc2
    # --- velocity bounds (JointLimiter.velocity_bounds)
    lo = work[20, 0:n]
    hi = work[21, 0:n]
    factor = fp[F_HEADROOM] / fp[F_DT]
    for k in range(n):
        x = (lim[0, k] - q[k]) * factor
        lo[k] = min(max(x, -lim[2, k]), 0.0)
        x = (lim[1, k] - q[k]) * factor
        hi[k] = min(max(x, 0.0), lim[2, k])
    # --- solver
    qdot = work[22, 0:n]
    u = work[23:29, 0:6]
    s = work[29, 0:6]
    vv = work[30:37, 0:6]
    kind = ip[I_PINV]
    sig0 = fp[F_SIGMA0]
    nu = fp[F_NU]
    lam = fp[F_DAMPING]
    method = ip[I_METHOD]
    rhs = work[72, 0:6]
    rows = work[73:78, 0:n]
    for k in range(n):
        qdot[k] = 0.0
    if method == 2:  # RJM
        for r in range(5):
            src = ip[I_ROWS + r]
            for k in range(n):
                rows[r, k] = jac[src, k]
        for i in range(3):
            rhs[i] = -vb[i] + fp[F_KP + i] * dp_task[i]
        for r in range(3, 5):
            ax = ip[I_ROWS + r] - 3
            rhs[r] = fp[F_KO + ax] * diag[3 + ax] - wb[ax]
        _pinv_apply(rows, 5, n, rhs, kind, sig0, nu, lam, qdot, u, s, vv)
    elif method == 1:  # NBM
        for i in range(3):
            rhs[i] = -vb[i]
            if ip[I_FEEDBACK] == 1:
                rhs[i] = rhs[i] + fp[F_KP + i] * dp_task[i]
        _pinv_apply(jac, 3, n, rhs, kind, sig0, nu, lam, qdot, u, s, vv)
        xi0 = work[78, 0:n]
        wrows = work[79:82, 0:n]
        for r in range(3):
            for k in range(n):
                wrows[r, k] = jac[3 + r, k]
            rhs[r] = fp[F_KO + r] * diag[3 + r] - wb[r]
        _pinv_apply(wrows, 3, n, rhs, kind, sig0, nu, lam, xi0, u, s, vv)
        # N ξ0 = ξ0 − J⁺ (J ξ0), J⁺ the Moore–Penrose inverse of J_Mv
        jx = work[82, 0:3]
        for r in range(3):
            acc = 0.0
            for k in range(n):
                acc += jac[r, k] * xi0[k]
            jx[r] = acc
        back = work[83, 0:n]
        _pinv_apply(jac, 3, n, jx, 2, sig0, nu, lam, back, u, s, vv)
        for k in range(n):
            qdot[k] = qdot[k] + (xi0[k] - back[k])
    for k in range(n):
        if not math.isfinite(qdot[k]):
            return INVALID_INPUT
    # --- bound activity, clamp and activation (JointLimiter.apply)
    status = 0
    speed_bound = False
    position_bound = False
    for k in range(n):
        a_lo = qdot[k] <= lo[k] + 1e-9
        a_hi = qdot[k] >= hi[k] - 1e-9
        sb = (a_lo and lo[k] <= -lim[2, k]) or (a_hi and hi[k] >= lim[2, k])
        speed_bound = speed_bound or sb
        position_bound = position_bound or ((a_lo or a_hi) and not sb)
    vel_clipped = False
    pos_clipped = False
    frozen = False
    for k in range(n):
        vk = min(max(qdot[k], -lim[2, k]), lim[2, k])
        if vk != qdot[k]:
            vel_clipped = True
        ok_ = min(max(vk, lo[k]), hi[k])
        bound = ok_ != vk
        if bound:
            pos_clipped = True
        if ip[I_CLAMP] == 1:
            if q[k] <= lim[0, k] or q[k] >= lim[1, k]:
                activation[k] = 0.0
            ok_ = ok_ * activation[k]
            if bound:
                activation[k] = 0.0
        out[k] = ok_
    if ip[I_CLAMP] == 1:
        for k in range(n):
            if activation[k] == 0.0:
                frozen = True
    # --- status (σ_min of J_Mv)
    _svd_rows(jac, 3, n, u, s, vv)
    smin = min(s[0], min(s[1], s[2]))
    diag[6] = smin
    if smin < fp[F_SINGULAR]:
        status |= NEAR_SINGULARITY
    if vel_clipped or speed_bound:
        status |= VELOCITY_LIMITED
    if pos_clipped or position_bound:
        status |= AT_JOINT_LIMIT
    if frozen:
        status |= JOINT_FROZEN
    return status


def pack_params(
    config: object, n: int, rows: tuple[int, ...], base_is_root: bool, headroom: float
) -> tuple[np.ndarray, np.ndarray]:
    """Integer and float parameter arrays of ``control_step`` for a ControllerConfig."""
    c: Any = config
    ip = np.zeros(I_SIZE, dtype=np.int64)
    ip[I_METHOD] = METHOD_CODES[c.solver]
    ip[I_PINV] = PINV_CODES[c.pinv]
    ip[I_FEEDBACK] = int(c.position_feedback)
    ip[I_CLAMP] = 1 if c.clamp == "paper" else 0
    ip[I_ESTIMATOR] = ESTIMATOR_CODES[c.estimator]
    ip[I_N] = n
    ip[I_ROOT] = int(base_is_root)
    ip[I_ROWS : I_ROWS + 5] = rows
    ip[I_ROTATION] = int(c.rotation)
    ip[I_PREDICT] = int(c.predict)
    ip[I_REFINE] = int(c.home_refine)
    fp = np.zeros(F_SIZE)
    fp[F_SIGMA0] = c.sigma0
    fp[F_NU] = c.nu
    fp[F_DAMPING] = c.damping
    fp[F_DT] = c.dt
    fp[F_HEADROOM] = headroom
    fp[F_MAXSPEED] = c.max_torso_speed
    fp[F_SINGULAR] = c.singularity_threshold
    fp[F_KP : F_KP + 3] = np.broadcast_to(np.asarray(c.k_p, dtype=float), (3,))
    fp[F_KO : F_KO + 3] = np.broadcast_to(np.asarray(c.k_o, dtype=float), (3,))
    fp[F_LATENCY] = c.latency
    pack_tuning(c.kalman_tuning(), fp)
    fp[F_REF_TOL] = c.home_refine_tolerance
    fp[F_REF_ROT] = math.radians(c.home_refine_tolerance_deg)
    return ip, fp


def pack_tuning(tuning: object, fp: np.ndarray) -> None:
    """The Kalman / IMM noise parameters (an ImmTuning) into the float parameters."""
    tu: Any = tuning
    fp[F_QPOS], fp[F_RPOS] = tu.process_pos, tu.meas_pos
    fp[F_QROT], fp[F_RROT] = tu.process_rot, tu.meas_rot
    fp[F_WALK], fp[F_STAY] = tu.static_walk, tu.stay


def pack_home(
    home: object,
    r_hb: FloatArray,
    p_hb: FloatArray,
    r_root: FloatArray,
    p_root: FloatArray,
    out: np.ndarray,
) -> None:
    """The home frame and the fixed transforms into ``out`` (layout H_*)."""
    h: Any = home
    out[H_RI_H0 : H_RI_H0 + 9] = np.asarray(h.r_i_h0).reshape(9)
    out[H_P_H0 : H_P_H0 + 3] = h.p_h0
    out[H_P_E0 : H_P_E0 + 3] = h.p_e0_b
    out[H_Q_E0 : H_Q_E0 + 4] = h.q_e0_b
    out[H_Q_H0 : H_Q_H0 + 4] = h.q_h0
    out[H_R_HB : H_R_HB + 9] = np.asarray(r_hb).reshape(9)
    out[H_Q_HB : H_Q_HB + 4] = matrix_to_quat(np.asarray(r_hb))
    out[H_P_HB : H_P_HB + 3] = p_hb
    out[H_R_ROOT : H_R_ROOT + 9] = np.asarray(r_root).reshape(9)
    out[H_P_ROOT : H_P_ROOT + 3] = p_root


def reset_state(
    est: np.ndarray, ip: np.ndarray, fp: np.ndarray, sample: object, q_h0: FloatArray
) -> None:
    """The state array at homing on ``sample``: what the estimators' and the controller's
    ``reset`` set (the user is still: zero velocities, the IMM's static mode at 0.9)."""
    s: Any = sample
    est[:] = 0.0
    est[E_TLAST] = est[E_T] = s.t
    est[E_PLAST : E_PLAST + 3] = s.p
    est[E_P : E_P + 3] = s.p
    est[E_Q : E_Q + 4] = s.q
    if ip[I_ESTIMATOR] == ESTIMATOR_CODES["sample"]:  # starts from the sample's velocities
        if s.v is not None:
            est[E_V : E_V + 3] = s.v
        if s.w is not None:
            est[E_W : E_W + 3] = s.w
    est[E_QREF : E_QREF + 4] = quat_normalize(s.q)
    est[E_REFINING] = float(ip[I_REFINE])
    est[E_HN] = 1.0
    est[E_HSP : E_HSP + 3] = s.p
    est[E_HSQ : E_HSQ + 4] = q_h0
    kx = est[K_X : K_X + 18].reshape(2, 3, 3)
    kp = est[K_P : K_P + 18].reshape(2, 3, 3)
    mx = est[M_X : M_X + 36].reshape(2, 2, 3, 3)
    mp = est[M_P : M_P + 108].reshape(2, 2, 3, 3, 3)
    mmu = est[M_MU : M_MU + 12].reshape(2, 2, 3)
    start = ((s.p, fp[F_RPOS], 0.01, 0.1), (np.zeros(3), fp[F_RROT], 0.02, 0.2))
    for f, (value, r, rate_sd, acc_sd) in enumerate(start):
        kx[f, 0] = value
        kp[f, 0, 0] = r * r
        kp[f, 1, 1] = rate_sd * rate_sd
        kp[f, 2, 2] = acc_sd * acc_sd
        mx[f, :, :, 0] = value
        mp[f, :, :, 0, 0] = r * r
        mp[f, 1, :, 1, 1] = rate_sd * rate_sd
        mp[f, 1, :, 2, 2] = acc_sd * acc_sd
        mmu[f, 0] = 0.9
        mmu[f, 1] = 0.1


def home_from_state(home: np.ndarray, t0: float) -> tuple[float, ...]:
    """The refined home pose in ``home`` as (t0, p_h0, r_i_h0, q_h0) for a HomeFrame."""
    return (
        t0,
        home[H_P_H0 : H_P_H0 + 3].copy(),
        home[H_RI_H0 : H_RI_H0 + 9].reshape(3, 3).copy(),
        home[H_Q_H0 : H_Q_H0 + 4].copy(),
    )


def workspace(n: int) -> np.ndarray:
    """Scratch rows for ``control_step``."""
    return np.zeros((84, max(n, 6)))

"""Compiled hot path of the paper's methods (``none``, ``nbm``, ``rjm``) under P1.

Why by hand: the straightforward implementation (frames.py, filtering.py, solvers.py,
limits.py) spends ~130 µs per step, almost all of it in numpy's per-call overhead on 3-, 5- and
6-element arrays (dozens of calls, three SVDs). Here the whole step after Pinocchio's forward
kinematics — sample checks, finite-difference velocity, Section IV-B frames, the SVF / DLS /
Moore–Penrose pseudo-inverses by one-sided Jacobi SVD, NBM or RJM, the clamp and activation
matrix, the status bits — is one numba-compiled function, ~5 µs. The maths is the reference
modules' to the last operation; ``tests/test_fastpath.py`` checks that the two agree within
1e-12 over random configurations, trajectories and settings.

The controller uses this path when numba is installed and the configuration is one it covers
(method none/nbm/rjm with a fixed released axis, P1, the fd or sample estimator, no
prediction, no home refinement); otherwise it runs the reference implementation.
"""

from __future__ import annotations

import math

import numpy as np

from sracomp.spatial import FloatArray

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
METHOD_CODES = {"none": 0, "nbm": 1, "rjm": 2}
PINV_CODES = {"svf": 0, "dls": 1, "mp": 2}
# Layout of the float parameters.
F_SIGMA0, F_NU, F_DAMPING, F_DT, F_HEADROOM, F_MAXSPEED, F_SINGULAR = range(7)
F_KP, F_KO = 7, 10
F_SIZE = 13
# Layout of the home/geometry array.
H_RI_H0, H_P_H0, H_P_E0, H_Q_E0, H_R_HB, H_R_ROOT, H_P_ROOT = 0, 9, 12, 15, 19, 28, 37
H_SIZE = 40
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
def paper_step(
    ip,
    fp,
    home,
    state,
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
    q,
    out,
    diag,
    work,
):
    """One controller step of none/NBM/RJM under P1; see CompensationController.step.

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
    for k in range(n):
        ok = ok and math.isfinite(q[k])
    if not ok:
        return INVALID_INPUT
    dt_s = t - state[3]
    if not dt_s > 0.0:
        return INVALID_INPUT
    dx = p[0] - state[0]
    dy = p[1] - state[1]
    dz = p[2] - state[2]
    if math.sqrt(dx * dx + dy * dy + dz * dz) > fp[F_MAXSPEED] * dt_s:
        return REJECTED_JUMP
    vel = work[0, 0:3]
    if ip[I_ESTIMATOR] == 1:  # velocity carried by the sample
        if not has_v:
            return INVALID_INPUT
        for i in range(3):
            vel[i] = v[i]
    else:  # backward finite difference
        vel[0] = dx / dt_s
        vel[1] = dy / dt_s
        vel[2] = dz / dt_s
    for i in range(3):
        state[i] = p[i]
    state[3] = t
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
    # --- Section IV-B under P1, P2
    tmp = work[12, 0:3]
    dp_b = work[13, 0:3]
    for i in range(3):
        tmp[i] = home[H_P_H0 + i] - p[i]
    _mat3_vec(home, H_RI_H0, tmp, dp_b)  # Δp_H = Δp_B
    a3 = work[14, 0:3]
    b3 = work[15, 0:3]
    _mat3_vec(home, H_R_HB, home[H_P_E0 : H_P_E0 + 3], a3)
    _mat3_vec(home, H_R_HB, p_e, b3)
    for i in range(3):
        diag[i] = dp_b[i] + (a3[i] - b3[i])  # Δp_E = Δp_B + Δp_BE
    qe = work[16, 0:4]
    _matrix_to_quat(rot, qe)
    d0 = home[H_Q_E0]
    d1 = home[H_Q_E0 + 1]
    d2 = home[H_Q_E0 + 2]
    d3 = home[H_Q_E0 + 3]
    c0, c1, c2, c3 = qe[0], -qe[1], -qe[2], -qe[3]
    w_ = d0 * c0 - d1 * c1 - d2 * c2 - d3 * c3
    x_ = d0 * c1 + d1 * c0 + d2 * c3 - d3 * c2
    y_ = d0 * c2 - d1 * c3 + d2 * c0 + d3 * c1
    z_ = d0 * c3 + d1 * c2 - d2 * c1 + d3 * c0
    if w_ < 0.0:
        x_, y_, z_ = -x_, -y_, -z_
    diag[3] = x_
    diag[4] = y_
    diag[5] = z_
    dp_task = work[17, 0:3]
    _mat3t_vec(home, H_R_HB, diag[0:3], dp_task)
    v0 = work[18, 0:3]
    _mat3_vec(home, H_RI_H0, vel, v0)
    vb = work[19, 0:3]
    _mat3t_vec(home, H_R_HB, v0, vb)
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
    rhs = work[44, 0:6]
    rows = work[45:50, 0:n]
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
            rhs[r] = fp[F_KO + ax] * diag[3 + ax] - 0.0
        _pinv_apply(rows, 5, n, rhs, kind, sig0, nu, lam, qdot, u, s, vv)
    elif method == 1:  # NBM
        for i in range(3):
            rhs[i] = -vb[i]
            if ip[I_FEEDBACK] == 1:
                rhs[i] = rhs[i] + fp[F_KP + i] * dp_task[i]
        _pinv_apply(jac, 3, n, rhs, kind, sig0, nu, lam, qdot, u, s, vv)
        xi0 = work[50, 0:n]
        wrows = work[51:54, 0:n]
        for r in range(3):
            for k in range(n):
                wrows[r, k] = jac[3 + r, k]
            rhs[r] = fp[F_KO + r] * diag[3 + r] - 0.0
        _pinv_apply(wrows, 3, n, rhs, kind, sig0, nu, lam, xi0, u, s, vv)
        # N ξ0 = ξ0 − J⁺ (J ξ0), J⁺ the Moore–Penrose inverse of J_Mv
        jx = work[54, 0:3]
        for r in range(3):
            acc = 0.0
            for k in range(n):
                acc += jac[r, k] * xi0[k]
            jx[r] = acc
        back = work[55, 0:n]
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
    """Integer and float parameter arrays of ``paper_step`` for a ControllerConfig."""
    ip = np.zeros(I_ROWS + 5, dtype=np.int64)
    ip[I_METHOD] = METHOD_CODES[config.method]  # type: ignore[attr-defined]
    ip[I_PINV] = PINV_CODES[config.pinv]  # type: ignore[attr-defined]
    ip[I_FEEDBACK] = int(config.position_feedback)  # type: ignore[attr-defined]
    ip[I_CLAMP] = 1 if config.clamp == "paper" else 0  # type: ignore[attr-defined]
    ip[I_ESTIMATOR] = 1 if config.estimator == "sample" else 0  # type: ignore[attr-defined]
    ip[I_N] = n
    ip[I_ROOT] = int(base_is_root)
    ip[I_ROWS : I_ROWS + 5] = rows
    fp = np.zeros(F_SIZE)
    fp[F_SIGMA0] = config.sigma0  # type: ignore[attr-defined]
    fp[F_NU] = config.nu  # type: ignore[attr-defined]
    fp[F_DAMPING] = config.damping  # type: ignore[attr-defined]
    fp[F_DT] = config.dt  # type: ignore[attr-defined]
    fp[F_HEADROOM] = headroom
    fp[F_MAXSPEED] = config.max_torso_speed  # type: ignore[attr-defined]
    fp[F_SINGULAR] = config.singularity_threshold  # type: ignore[attr-defined]
    fp[F_KP : F_KP + 3] = np.broadcast_to(np.asarray(config.k_p, dtype=float), (3,))  # type: ignore[attr-defined]
    fp[F_KO : F_KO + 3] = np.broadcast_to(np.asarray(config.k_o, dtype=float), (3,))  # type: ignore[attr-defined]
    return ip, fp


def pack_home(
    home: object, r_hb: FloatArray, r_root: FloatArray, p_root: FloatArray, out: np.ndarray
) -> None:
    """The home frame and the fixed transforms into ``out`` (layout H_*)."""
    out[H_RI_H0 : H_RI_H0 + 9] = np.asarray(home.r_i_h0).reshape(9)  # type: ignore[attr-defined]
    out[H_P_H0 : H_P_H0 + 3] = home.p_h0  # type: ignore[attr-defined]
    out[H_P_E0 : H_P_E0 + 3] = home.p_e0_b  # type: ignore[attr-defined]
    out[H_Q_E0 : H_Q_E0 + 4] = home.q_e0_b  # type: ignore[attr-defined]
    out[H_R_HB : H_R_HB + 9] = np.asarray(r_hb).reshape(9)
    out[H_R_ROOT : H_R_ROOT + 9] = np.asarray(r_root).reshape(9)
    out[H_P_ROOT : H_P_ROOT + 3] = p_root


def workspace(n: int) -> np.ndarray:
    """Scratch rows for ``paper_step``."""
    return np.zeros((56, max(n, 6)))

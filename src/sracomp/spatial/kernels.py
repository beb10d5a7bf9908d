"""Quaternion and rotation kernels (numba) for the control step and the sensor models.

Why by hand: the step runs them on 3- and 4-element vectors and 3×3 matrices every period,
where numpy's per-call overhead (microseconds per call) would dominate; as numba kernels over
preallocated arrays they cost nanoseconds. They are *the* implementation — every caller uses
them, compiled or (``NUMBA_DISABLE_JIT=1``) as plain Python. Quaternions are (w, x, y, z);
rotation vectors in rad. The numpy helpers of :mod:`sracomp.spatial` are for everything off
the hot path.

``njit`` is the one jit decorator of sracomp's kernels: cached by the sources' content
(:mod:`sracomp.spatial.kernel_cache`).
"""

from __future__ import annotations

import math

import numba

# the compiled kernels' cache: keyed by the sources' content (see kernel_cache)
import sracomp.spatial.kernel_cache  # noqa: F401

njit = numba.njit(cache=True, nogil=True)
#: For a kernel with one caller whose own compile would repeat its callees' (see
#: :mod:`sracomp.compensation.step`).
njit_inline = numba.njit(cache=True, nogil=True, inline="always")


@njit
def matrix_to_quat(r, out):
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


@njit
def qmul_conj(a, b, out):
    """out = a ⊗ b* (Hamilton product with the conjugate of b), quaternions (w, x, y, z)."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], -b[1], -b[2], -b[3]
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw


@njit
def qmul(a, b, out):
    """out = a ⊗ b, quaternions (w, x, y, z); out must not alias a or b."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw


@njit
def quat_log(q, out):
    """estimation.quat_log: rotation vector (rad) of a unit quaternion, shortest path."""
    sign = 1.0 if q[0] >= 0.0 else -1.0
    vx, vy, vz = sign * q[1], sign * q[2], sign * q[3]
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    k = 2.0 if s < 1e-12 else 2.0 * math.atan2(s, abs(q[0])) / s
    out[0] = k * vx
    out[1] = k * vy
    out[2] = k * vz


@njit
def normalize_quat(q):
    """spatial.quat_normalize in place: unit norm, w ≥ 0."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = -1.0 if q[0] / n < 0.0 else 1.0
    for i in range(4):
        q[i] = sign * (q[i] / n)


@njit
def rotate_by(q, rv, out, tmp):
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
        normalize_quat(tmp)
    qmul(tmp, q, out)
    normalize_quat(out)


@njit
def left_jacobian_apply(phi, x, out):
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


@njit
def left_jacobian_inverse_apply(phi, x, out):
    """out = J_l(φ)⁻¹ x = x − ½ φ×x + c φ×(φ×x), c = 1/θ² − (1 + cos θ) / (2 θ sin θ)
    (θ = |φ| < π; c → 1/12 as θ → 0): the inverse of :func:`left_jacobian_apply`."""
    theta = math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    kx0 = phi[1] * x[2] - phi[2] * x[1]
    kx1 = phi[2] * x[0] - phi[0] * x[2]
    kx2 = phi[0] * x[1] - phi[1] * x[0]
    kk0 = phi[1] * kx2 - phi[2] * kx1
    kk1 = phi[2] * kx0 - phi[0] * kx2
    kk2 = phi[0] * kx1 - phi[1] * kx0
    if theta < 1e-4:
        c = 1.0 / 12.0
    else:
        c = 1.0 / theta**2 - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    out[0] = x[0] - 0.5 * kx0 + c * kk0
    out[1] = x[1] - 0.5 * kx1 + c * kk1
    out[2] = x[2] - 0.5 * kx2 + c * kk2


@njit
def quat_to_matrix(q, r):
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

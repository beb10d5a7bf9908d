"""Small spatial helpers: skew matrices, quaternions and rotations.

Conventions used throughout sracomp:

* quaternions are ``(w, x, y, z)`` (scalar first), unit norm, and sign-normalised to ``w >= 0``
  wherever they cross an interface;
* rotation matrices ``R_A^B`` map coordinates in frame A to coordinates in frame B;
* SI units (metres, radians, seconds).

These are written by hand rather than taken from :mod:`scipy.spatial.transform`: they run on the
controller's hot path on single 3-vectors, where SciPy's object construction costs more than the
arithmetic (tens of microseconds against one).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def as_f8(x: FloatArray) -> FloatArray:
    """``x`` as a C-contiguous float64 array (no copy when it is one already): the one layout
    the numba kernels are compiled, and cached, for."""
    return np.ascontiguousarray(x, dtype=np.float64)


def skew(k: FloatArray) -> FloatArray:
    """Skew-symmetric matrix ``k~`` with ``k~ @ a == cross(k, a)`` (the paper's Eq. 3)."""
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]], dtype=np.float64)


def quat_normalize(q: FloatArray) -> FloatArray:
    """Unit quaternion ``(w, x, y, z)`` with ``w >= 0``; raises ``ValueError`` on a zero norm."""
    q = np.asarray(q, dtype=np.float64)
    n = math.sqrt(float(q @ q))
    if not n > 1e-12 or not math.isfinite(n):
        raise ValueError("quaternion has zero or non-finite norm")
    out = q / n
    if out[0] < 0.0:
        out = -out
    return out


def quat_conjugate(q: FloatArray) -> FloatArray:
    """Conjugate (the inverse of a unit quaternion), ``(w, x, y, z)``."""
    return np.array([q[0], -q[1], -q[2], -q[3]], dtype=np.float64)


def quat_multiply(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product ``a ⊗ b`` of quaternions ``(w, x, y, z)``.

    ``a`` and ``b`` are (4,) vectors, or (4, N) arrays of N quaternions in columns.
    """
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        dtype=np.float64,
    )


def quat_to_matrix(q: FloatArray) -> FloatArray:
    """Rotation matrix of a unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ],
        dtype=np.float64,
    )


def matrix_to_quat(r: FloatArray) -> FloatArray:
    """Unit quaternion ``(w, x, y, z)``, ``w >= 0``, of a rotation matrix (Shepperd's method)."""
    t = r[0, 0] + r[1, 1] + r[2, 2]
    if t > 0.0:
        s = math.sqrt(t + 1.0) * 2.0
        q = np.array(
            [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        )
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2.0
        q = np.array(
            [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
        )
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2.0
        q = np.array(
            [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
        )
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2.0
        q = np.array(
            [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
        )
    return quat_normalize(q)


def quat_from_axis_angle(axis: FloatArray, angle: float) -> FloatArray:
    """Quaternion ``(w, x, y, z)`` of a rotation by ``angle`` (rad) about ``axis``."""
    axis = np.asarray(axis, dtype=np.float64)
    n = float(np.linalg.norm(axis))
    if n < 1e-15:
        return np.array([1.0, 0.0, 0.0, 0.0])
    h = 0.5 * angle
    return quat_normalize(np.concatenate(([math.cos(h)], math.sin(h) * axis / n)))


def quat_from_rotvec(rv: FloatArray) -> FloatArray:
    """Quaternion ``(w, x, y, z)`` of a rotation vector (axis × angle, rad)."""
    rv = np.asarray(rv, dtype=np.float64)
    return quat_from_axis_angle(rv, float(np.linalg.norm(rv)))


def relative_rotvec(q: FloatArray, q_ref: FloatArray) -> FloatArray:
    """Rotation vectors (rad, axis × angle, angle in [0, π]) of ``q ⊗ q_ref⁻¹`` for each row of
    ``q`` (M, 4), quaternions (w, x, y, z): the rotation since ``q_ref`` expressed in the
    frame both are given in."""
    rel = quat_multiply(np.asarray(q, dtype=np.float64).T, quat_conjugate(q_ref)[:, None]).T
    rel[rel[:, 0] < 0.0] *= -1.0
    v = rel[:, 1:]
    s = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(s, rel[:, 0])
    scale = np.where(s > 1e-12, angle / np.where(s > 0, s, 1.0), 2.0)
    return v * scale[:, None]


def quat_angle(q: FloatArray) -> float:
    """Rotation angle (rad, in [0, π]) of a unit quaternion ``(w, x, y, z)``."""
    v = math.sqrt(float(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]))
    return 2.0 * math.atan2(v, abs(float(q[0])))


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> FloatArray:
    """Rotation matrix ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (the URDF convention, radians)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_angle_between(r_a: FloatArray, r_b: FloatArray) -> float:
    """Angle (rad) of the relative rotation ``R_a^T R_b``."""
    c = 0.5 * (float(np.trace(r_a.T @ r_b)) - 1.0)
    return math.acos(min(1.0, max(-1.0, c)))

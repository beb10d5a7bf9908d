"""Closest points of two line segments, and the distance between two capsules (numba kernels).

A capsule is a segment ``[a0, a1]`` (m) swept by a sphere of radius ``r`` (m); a sphere is a
capsule whose two ends coincide. The distance between two capsules' surfaces is the distance
between their segments less both radii (negative: they overlap), and its witness points lie on
the segment between the segments' closest points. The closed form is the one of C. Ericson,
*Real-Time Collision Detection* (Morgan Kaufmann 2005), §5.1.9 "Closest points of two line
segments": minimise ‖(p0 + s d1) − (q0 + t d2)‖² over s, t ∈ [0, 1], clamping s, recomputing
t, and clamping t, with the degenerate (point) segments handled first.

Why by hand: the control step evaluates tens of link–body pairs every period, and coal's
Python bindings cost microseconds a call; these kernels cost tens of nanoseconds. The tests
check them against coal (installed with Pinocchio) on random pairs.
"""

from __future__ import annotations

import math

from sracomp.spatial.kernels import njit

#: Below this squared length (m²) a segment is a point: 1e-12 m, so treating it as its first
#: end errs by at most that much (1e-18, a nanometre, erred by 1e-9 m: a test caught it).
POINT_EPS = 1e-24


@njit
def _clamp01(x):
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@njit
def segment_params(p0, p1, q0, q1):
    """The parameters (s, t) ∈ [0, 1]² of the closest points p0 + s (p1 − p0) and
    q0 + t (q1 − q0) of two segments (3-vectors, m)."""
    d1x, d1y, d1z = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    d2x, d2y, d2z = q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]
    rx, ry, rz = p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    if a <= POINT_EPS and e <= POINT_EPS:
        return 0.0, 0.0
    if a <= POINT_EPS:
        return 0.0, _clamp01(f / e)
    c = d1x * rx + d1y * ry + d1z * rz
    if e <= POINT_EPS:
        return _clamp01(-c / a), 0.0
    b = d1x * d2x + d1y * d2y + d1z * d2z
    denom = a * e - b * b
    s = _clamp01((b * f - c * e) / denom) if denom > 0.0 else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        return _clamp01(-c / a), 0.0
    if t > 1.0:
        return _clamp01((b - c) / a), 1.0
    return s, t


@njit
def capsule_distance(a0, a1, ra, b0, b1, rb, wa, wb):
    """The distance (m) between the surfaces of capsules ``[a0, a1]`` radius ``ra`` and
    ``[b0, b1]`` radius ``rb`` (negative: they overlap by that much), and its witness points
    into ``wa`` (on the first capsule's surface) and ``wb`` (on the second's). For overlapping
    or touching segments the witnesses are the segments' closest points."""
    s, t = segment_params(a0, a1, b0, b1)
    dx = dy = dz = 0.0
    for i in range(3):
        pa = a0[i] + s * (a1[i] - a0[i])
        pb = b0[i] + t * (b1[i] - b0[i])
        wa[i], wb[i] = pa, pb
    dx, dy, dz = wb[0] - wa[0], wb[1] - wa[1], wb[2] - wa[2]
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dist > ra + rb:
        k_a, k_b = ra / dist, rb / dist
        wa[0] += k_a * dx
        wa[1] += k_a * dy
        wa[2] += k_a * dz
        wb[0] -= k_b * dx
        wb[1] -= k_b * dy
        wb[2] -= k_b * dz
    return dist - ra - rb

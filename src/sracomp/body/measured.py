"""The wearer's body from the segments the input measures (issue 37): the head, the neck and
both arms as capsules in the torso frame Σ_H, in place of the standard body's guesses.

The input gives the origins of the Xsens segments of :data:`sracomp.motion.trajectory.
BODY_SEGMENTS` in Σ_I (each segment's origin is its proximal joint) and, where measured, the
head segment's orientation. From them, in Σ_H (``R_Hᵀ (x − p_H)`` with the torso's own pose of
the same sample):

* **head** — a sphere of the standard radius about C1 + R_head · (2 cm forward, 8 cm up)
  (:data:`sracomp.body.model.HEAD_OFFSET`, scaled with the wearer's height); R_head the head's
  measured orientation, else the torso's (positions only: the head's position is measured, its
  turn is not);
* **neck** — C7 (the Neck segment's origin) → C1 (the Head's);
* **upper arm, forearm, hand** per side — shoulder → elbow → wrist, and the hand from the wrist
  one hand length on along the forearm (Winter's 0.108 H less its radius).

Each part needs its segments; a part the input lacks is NaN and the standard body's guess stays.
Pure maths: no I/O. The maths is in two numba kernels, :func:`torso_local` and
:func:`torso_capsules`, which the controller's step calls on its preallocated arrays each
sample and the functions here on fresh ones (by hand, not numpy: eight 3-vectors a sample,
where numpy's per-call overhead cost ~40 µs of the step).
"""

from __future__ import annotations

import math

import numpy as np

from sracomp.body.model import HAND, HEAD_OFFSET, RADII, REFERENCE_HEIGHT
from sracomp.motion.trajectory import BODY_SEGMENTS
from sracomp.spatial import FloatArray, as_f8
from sracomp.spatial.kernels import njit, quat_to_matrix

#: The measured parts in their slot order: (name, body part, radius key).
MEASURED_PARTS = (
    ("measured head", "head", "head"),
    ("measured neck", "neck", "neck"),
    ("measured right upper arm", "arms", "upper_arm"),
    ("measured right forearm", "arms", "forearm"),
    ("measured right hand", "arms", "hand"),
    ("measured left upper arm", "arms", "upper_arm"),
    ("measured left forearm", "arms", "forearm"),
    ("measured left hand", "arms", "hand"),
)
_SEG = {name: i for i, name in enumerate(BODY_SEGMENTS)}
#: Each slot's segments: (from, to) origins, or the head's (C1, None); the hand (wrist, the
#: forearm's origin: the direction it continues in).
_ENDS = (("Head", None), ("Neck", "Head"), ("RightUpperArm", "RightForeArm"),
         ("RightForeArm", "RightHand"), ("RightHand", "RightForeArm"),
         ("LeftUpperArm", "LeftForeArm"), ("LeftForeArm", "LeftHand"),
         ("LeftHand", "LeftForeArm"))  # fmt: skip
#: The same as index arrays into BODY_SEGMENTS' rows, the hands' slots, the radii (H = 1.75 m).
_FIRST = np.array([_SEG[first] for first, _ in _ENDS])
_SECOND = np.array([_SEG[first if second is None else second] for first, second in _ENDS])
_IS_HAND = np.array([r == "hand" for _, _, r in MEASURED_PARTS])
_RADIUS = np.array([RADII[r] for _, _, r in MEASURED_PARTS])
_HEAD_OFFSET = np.asarray(HEAD_OFFSET, dtype=np.float64)


def replaced_parts(measured: np.ndarray) -> set[str]:
    """The standard body's parts (``Capsule.part``: head, neck, arms) the measured slots
    ``measured`` ((8,) bool, :data:`MEASURED_PARTS` order) stand in for: a part measured at all
    replaces the standard body's every capsule of it (the head's sweep, both hanging arms)."""
    return {MEASURED_PARTS[i][1] for i in np.flatnonzero(measured)}


def in_torso(p_h: FloatArray, q_h: FloatArray, segments: FloatArray,
             head_q: FloatArray | None = None) -> tuple[FloatArray, FloatArray | None]:
    """The segments' origins ``segments`` ((8, 3), m, Σ_I) in Σ_H, ``R_Hᵀ (x − p_H)`` with the
    torso's pose ``p_h`` (m, Σ_I), ``q_h`` (w, x, y, z), and the head's orientation ``head_q``
    (w, x, y, z, Σ_I) in Σ_H as a rotation matrix, ``R_Hᵀ R_head`` (None when not measured).
    :func:`torso_local` on fresh arrays."""
    local, r_head = np.empty((len(BODY_SEGMENTS), 3)), np.empty((3, 3))
    has_head = head_q is not None
    torso_local(as_f8(p_h), as_f8(q_h), as_f8(segments), as_f8(head_q) if has_head else _NO_Q,
                has_head, local, r_head, np.empty((3, 3)))  # fmt: skip
    return local, (r_head if has_head else None)


def measured_capsules(p_h: FloatArray, q_h: FloatArray, segments: FloatArray,
                      head_q: FloatArray | None = None,
                      height: float = REFERENCE_HEIGHT) -> FloatArray:  # fmt: skip
    """The measured parts (:data:`MEASURED_PARTS`) in Σ_H as rows ``[a (3), b (3), radius]``
    ((8, 7); m), NaN rows for parts whose segments are not measured. ``p_h`` (m, Σ_I) and
    ``q_h`` (w, x, y, z) the torso's pose, ``segments`` (8, 3) the origins of
    :data:`~sracomp.motion.trajectory.BODY_SEGMENTS` in Σ_I, ``head_q`` the head's orientation
    (w, x, y, z; None: the torso's), ``height`` the wearer's (m)."""
    return capsules_in_torso(*in_torso(p_h, q_h, segments, head_q), height)


def capsules_in_torso(local: FloatArray, r_head: FloatArray | None = None,
                      height: float = REFERENCE_HEIGHT) -> FloatArray:  # fmt: skip
    """:func:`measured_capsules` from the segments' origins already in Σ_H (``local``, (8, 3),
    m, :func:`in_torso`) and the head's orientation in Σ_H (``r_head``, 3×3; None:
    the torso's). :func:`torso_capsules` on a fresh array."""
    out = np.empty((len(MEASURED_PARTS), 7))
    torso_capsules(as_f8(local), _EYE if r_head is None else as_f8(r_head),
                   height / REFERENCE_HEIGHT, out)  # fmt: skip
    return out


_NO_Q = np.array([1.0, 0.0, 0.0, 0.0])
_EYE = np.eye(3)


@njit
def torso_local(p_h, q_h, segments, head_q, has_head, local, r_head, r_h):
    """The kernel of :func:`in_torso` (the controller's step calls it each sample): ``local``
    ((8, 3), m) ← R_Hᵀ (x − p_H) row by row; ``r_head`` (3×3) ← R_Hᵀ R_head when ``has_head``
    (``head_q``: w, x, y, z in Σ_I), else the identity (the torso's own orientation); ``r_h``
    (3×3) ← R_H, from ``q_h`` (w, x, y, z). NaN segments stay NaN."""
    quat_to_matrix(q_h, r_h)
    for i in range(segments.shape[0]):
        for j in range(3):
            local[i, j] = ((segments[i, 0] - p_h[0]) * r_h[0, j]
                           + (segments[i, 1] - p_h[1]) * r_h[1, j]
                           + (segments[i, 2] - p_h[2]) * r_h[2, j])  # fmt: skip
    if not has_head:
        for i in range(3):
            for j in range(3):
                r_head[i, j] = 1.0 if i == j else 0.0
        return
    quat_to_matrix(head_q, r_head)  # R_head, then R_Hᵀ R_head column by column
    for j in range(3):
        c0, c1, c2 = r_head[0, j], r_head[1, j], r_head[2, j]
        for i in range(3):
            r_head[i, j] = r_h[0, i] * c0 + r_h[1, i] * c1 + r_h[2, i] * c2


@njit
def torso_capsules(local, r_head, k, out):
    """The kernel of :func:`capsules_in_torso`: the eight parts' rows ``[a, b, radius]`` (m,
    Σ_H) into ``out`` (8, 7) from the segments' origins ``local`` ((8, 3), Σ_H) and the head's
    orientation ``r_head`` (3×3, Σ_H; the identity: the torso's), ``k`` the wearer's height
    over :data:`~sracomp.body.model.REFERENCE_HEIGHT`. The head a sphere about C1 + r_head ·
    k·HEAD_OFFSET; each hand from the wrist one hand length on (less its radius) along the
    forearm's direction; a row with any non-finite value is NaN."""
    for s in range(_FIRST.shape[0]):
        first, second = _FIRST[s], _SECOND[s]
        radius = _RADIUS[s] * k
        for j in range(3):
            out[s, j] = local[first, j]
            out[s, 3 + j] = local[second, j]
        out[s, 6] = radius
        if s == 0:  # the head: a sphere about C1 + the head's offset
            for j in range(3):
                c = local[first, j] + k * (r_head[j, 0] * _HEAD_OFFSET[0]
                                           + r_head[j, 1] * _HEAD_OFFSET[1]
                                           + r_head[j, 2] * _HEAD_OFFSET[2])  # fmt: skip
                out[s, j] = out[s, 3 + j] = c
        elif _IS_HAND[s]:  # wrist − elbow: on from the wrist, away from the elbow
            dx = local[first, 0] - local[second, 0]
            dy = local[first, 1] - local[second, 1]
            dz = local[first, 2] - local[second, 2]
            length = math.sqrt(dx * dx + dy * dy + dz * dz)
            on = max(HAND * k * REFERENCE_HEIGHT - radius, 0.0)
            scale = on / length if length > 1e-6 else math.nan
            out[s, 3] = local[first, 0] + dx * scale
            out[s, 4] = local[first, 1] + dy * scale
            out[s, 5] = local[first, 2] + dz * scale
        finite = True
        for j in range(7):
            finite = finite and math.isfinite(out[s, j])
        if not finite:
            for j in range(7):
                out[s, j] = math.nan

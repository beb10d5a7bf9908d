"""The arm's links as capsules along its joint origins (Σ_B, metres).

Link ``k`` runs from the origin of joint ``k`` to that of joint ``k + 1`` (the first from the
base frame's origin, the last to the EE), swept by ``radius`` (a per-arm option: 4 cm by
default, a lightweight arm's link). A link whose ends the joints barely move relative to the base
(less than :data:`MOUNT_SWING`) — the base itself, a link along the first joint's axis or a few
centimetres off it — is placed by the mount: its clearance from the body is the mount's, not
the posture's or the controller's (:attr:`ArmLink.mount_placed`). So is the first ``radius``
of the next link, whose start the mount places too (:attr:`ArmLink.from_mount`): the sphere
about that joint's origin is the mount link's end cap, and no command moves it (on the Gen3
lite the upper arm's end at ``joint_2``: 4 mm/rad from ``joint_1``'s axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.kinematics.arm import ArmModel
from sracomp.spatial import FloatArray

#: The default link radius (m).
LINK_RADIUS = 0.04
#: A link whose ends move less than this (m) over the joints' range is placed by the mount:
#: on the Gen3 lite the base → joint_2 links (joint_2 swings on a 3 cm circle about joint_1's
#: axis: at most 6 cm), which no posture takes farther from the head — the mount's clearance
#: (issue 37), not the posture's; the next link's far end moves by tens of centimetres.
MOUNT_SWING = 0.08


@dataclass(frozen=True)
class ArmLink:
    """Link ``name`` between joint origins ``start`` and ``end`` (indices into the points of
    :func:`arm_points`: 0 the base's origin, ``k`` joint ``k``'s, n + 1 the EE); ``from_mount``:
    its start is placed by the mount, and its capsule begins one radius along it."""

    name: str
    start: int
    end: int
    mount_placed: bool
    from_mount: bool = False


def arm_points(arm: ArmModel, q: FloatArray) -> FloatArray:
    """The base's origin, every joint's origin and the EE in Σ_B at ``q`` ((n + 2, 3), m)."""
    ee = arm.fk(np.asarray(q, dtype=np.float64))[0]
    return np.vstack((np.zeros(3), arm.joint_origins(q), ee))


def link_segment(a: FloatArray, b: FloatArray, link: ArmLink,
                 radius: float) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """The segment of ``link`` from joint origins ``a`` to ``b`` (m): begun ``radius`` along
    it when its start is the mount's (:attr:`ArmLink.from_mount`)."""
    length = float(np.linalg.norm(b - a))
    if not link.from_mount or length <= 0.0:
        return a, b
    return a + min(radius / length, 1.0) * (b - a), b


def arm_links(arm: ArmModel, samples: int = 16, seed: int = 0) -> list[ArmLink]:
    """The arm's links, each marked mount-placed when its ends stay within :data:`MOUNT_SWING`
    over ``samples`` random configurations within the joint limits. Links of zero length (two
    joint origins at one point) are left out."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(arm.limits.lower), arm.limits.lower, -np.pi)
    hi = np.where(np.isfinite(arm.limits.upper), arm.limits.upper, np.pi)
    pts = np.array([arm_points(arm, rng.uniform(lo, hi)) for _ in range(samples)])
    spread = np.max(np.linalg.norm(pts - pts[0], axis=2), axis=0)  # per point, m
    names = ["base", *arm.joint_names, "ee"]
    links = []
    for k in range(len(names) - 1):
        if np.linalg.norm(pts[0, k + 1] - pts[0, k]) < 1e-6:
            continue
        fixed = bool(spread[k] < MOUNT_SWING and spread[k + 1] < MOUNT_SWING)
        from_mount = bool(not fixed and spread[k] < MOUNT_SWING)
        links.append(ArmLink(f"{names[k]}→{names[k + 1]}", k, k + 1, fixed, from_mount))
    return links

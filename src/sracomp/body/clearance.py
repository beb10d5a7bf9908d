"""The clearance between the arm and the wearer: for every pair of an arm link and a body
part, the distance between their surfaces (m; negative: they overlap), from the closed-form
capsule distance of :func:`sracomp.spatial.segments.capsule_distance`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.body.arm_shape import LINK_RADIUS, ArmLink, arm_points, link_segment
from sracomp.body.model import Capsule
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial import FloatArray
from sracomp.spatial.segments import capsule_distance


@dataclass(frozen=True)
class Clearance:
    """The smallest distance (m) between a body ``part`` and the arm: the link and body
    capsule that come closest, their witness points (m, Σ_H), and whether the link is placed
    by the mount alone."""

    part: str
    distance: float
    link: str
    body: str
    mount_placed: bool
    on_link: FloatArray
    on_body: FloatArray


def link_capsules(arm: ArmModel, mount: Mount, q: FloatArray, links: list[ArmLink],
                  radius: float = LINK_RADIUS) -> list[Capsule]:  # fmt: skip
    """The arm's links at ``q`` as capsules in Σ_H (the mount: Σ_B at ``p_hb``, turned by
    ``r_hb``; a link whose start the mount places begins one radius along it,
    :func:`~sracomp.body.arm_shape.link_segment`)."""
    pts = mount.p_hb + arm_points(arm, q) @ mount.r_hb.T
    return [Capsule(k.name, "arm", *link_segment(pts[k.start], pts[k.end], k, radius), radius)
            for k in links]  # fmt: skip


def clearances(arm_caps: list[Capsule], links: list[ArmLink],
               body: list[Capsule]) -> dict[tuple[str, bool], Clearance]:  # fmt: skip
    """Per body part and per kind of link (moved by the joints, or placed by the mount: the
    key's bool), the closest pair (:class:`Clearance`)."""
    wa, wb = np.zeros(3), np.zeros(3)
    best: dict[tuple[str, bool], Clearance] = {}
    for cap, link in zip(arm_caps, links, strict=True):
        for part in body:
            d = capsule_distance(cap.a, cap.b, cap.radius, part.a, part.b, part.radius, wa, wb)
            key = (part.part, link.mount_placed)
            if key not in best or d < best[key].distance:
                best[key] = Clearance(part.part, float(d), link.name, part.name,
                                      link.mount_placed, wa.copy(), wb.copy())  # fmt: skip
    return best


#: A link closer than this to a body part is "near" (m): the safety distance d_s of the
#: velocity dampers (mc_rtc's 0.05 m; issue 37's default).
NEAR = 0.05


@dataclass(frozen=True)
class PartClearance:
    """Over a run, one body part's smallest distance (m) from the arm's points the joints move
    (or, ``mount_placed``, the points the mount places: see
    :func:`sracomp.compensation.clearance.run_clearance`), the closest link, when (s), and how
    long (s) any such point was nearer than :data:`NEAR`."""

    part: str
    mount_placed: bool
    distance: float
    link: str
    at: float
    near_s: float

    def as_dict(self) -> dict[str, object]:
        return {"part": self.part, "links": "mount" if self.mount_placed else "joints",
                "min_m": self.distance, "link": self.link, "at_s": self.at,
                "below_near_s": self.near_s}  # fmt: skip

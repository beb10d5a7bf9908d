"""The clearance between the arm and the wearer: for every pair of an arm link and a body
part, the distance between their surfaces (m; negative: they overlap), from the closed-form
capsule distance of :func:`sracomp.spatial.segments.capsule_distance`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.body.arm_shape import LINK_RADIUS, ArmLink, arm_points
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
    ``r_hb``)."""
    pts = mount.p_hb + arm_points(arm, q) @ mount.r_hb.T
    return [Capsule(k.name, "arm", pts[k.start], pts[k.end], radius) for k in links]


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
    """Over a run, one body part's smallest distance (m) from the links the joints move (or,
    ``mount_placed``, the links the mount places), the closest link, when (s), and how long
    (s) any such link was nearer than :data:`NEAR`."""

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


def run_clearance(arm: ArmModel, mount: Mount, t: FloatArray, q: FloatArray,
                  body: list[Capsule], links: list[ArmLink], radius: float = LINK_RADIUS,
                  near: float = NEAR) -> list[PartClearance]:  # fmt: skip
    """Per body part and kind of link, the clearance over the rows ``q`` (joints, rad) at
    times ``t`` (s) of a run, the body given in Σ_H (it rides on T8 with the arm: the
    clearance is a function of the joints alone). Time below ``near`` counts each row's span
    to the next."""
    from sracomp.spatial.segments import nearest_links

    body_a = np.array([c.a for c in body])
    body_b = np.array([c.b for c in body])
    body_r = np.array([c.radius for c in body])
    dt = np.diff(t, append=t[-1]) if len(t) else t
    pts = np.ascontiguousarray(mount.p_hb + arm.points_of(q) @ mount.r_hb.T)
    out: list[PartClearance] = []
    for placed in (False, True):
        chosen = [k for k in links if k.mount_placed == placed]
        if not chosen:
            continue
        starts = np.array([k.start for k in chosen], dtype=np.int64)
        ends = np.array([k.end for k in chosen], dtype=np.int64)
        dist = np.empty((len(q), len(body)))
        which = np.empty((len(q), len(body)), dtype=np.int64)
        for i, row in enumerate(pts):
            nearest_links(row, starts, ends, radius, body_a, body_b, body_r, dist[i], which[i])
        for part in dict.fromkeys(c.part for c in body):
            if placed and part == "support":  # the mount's links sit on the support
                continue
            cols = [j for j, c in enumerate(body) if c.part == part]
            per_row = dist[:, cols].min(axis=1)
            i = int(np.argmin(per_row))
            j = cols[int(np.argmin(dist[i, cols]))]
            out.append(PartClearance(part, placed, float(per_row[i]), chosen[which[i, j]].name,
                                     float(t[i]), float(np.sum(dt[per_row < near]))))  # fmt: skip
    return sorted(out, key=lambda c: c.distance)

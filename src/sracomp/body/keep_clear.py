"""The working posture's clearance from the wearer as a constraint of the posture search
(issue 37): every link the joints move at least ``clearance`` from the body parts an arm on a
shoulder can reach — the head's sweep, the neck, the trunk and the shoulder support — surface
to surface (m).

:class:`KeepClear` gives the posture search (:func:`sracomp.kinematics.posture.clear_posture`,
which cannot import this layer) the distances per link × body capsule at a posture, and the
smallest: the search judges each posture by the smallest over the torso excursion.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sracomp.body.arm_shape import LINK_RADIUS, ArmLink, arm_links
from sracomp.body.clearance import link_capsules
from sracomp.body.model import REFERENCE_HEIGHT, Capsule, standard_body
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial import FloatArray
from sracomp.spatial.segments import capsule_distance

#: The body parts the working posture keeps clear of (the wearer's own arms move and are
#: left to the controller).
KEPT_CLEAR = ("head", "neck", "trunk", "support")


@dataclass
class KeepClear:
    """Links the joints move ≥ ``clearance`` (m) from ``body`` (capsules in Σ_H).

    Attributes:
        arm, mount: the arm and where it is worn.
        clearance: the distance to keep (m, surface to surface).
        body: the capsules kept clear of (Σ_H, m).
        links: the arm's links the joints move (mount-placed ones are the mount's clearance).
        radius: the links' radius (m).
    """

    arm: ArmModel
    mount: Mount
    clearance: float
    body: list[Capsule]
    links: list[ArmLink]
    radius: float = LINK_RADIUS
    _wa: FloatArray = field(default_factory=lambda: np.zeros(3), repr=False)
    _wb: FloatArray = field(default_factory=lambda: np.zeros(3), repr=False)

    @classmethod
    def standard(cls, arm: ArmModel, mount: Mount, clearance: float,
                 height: float = REFERENCE_HEIGHT) -> KeepClear:  # fmt: skip
        """The standard body of a wearer ``height`` m tall (its :data:`KEPT_CLEAR` parts)."""
        body = [c for c in standard_body(height, arm_side=mount.side, mount_p_hb=mount.p_hb)
                if c.part in KEPT_CLEAR]  # fmt: skip
        links = [k for k in arm_links(arm) if not k.mount_placed]
        return cls(arm, mount, float(clearance), body, links)

    def distances(self, q: FloatArray) -> FloatArray:
        """Surface distances (m) of every moved link × body capsule at ``q``, link-major."""
        caps = link_capsules(self.arm, self.mount, q, self.links, self.radius)
        out = np.empty(len(self.links) * len(self.body))
        i = 0
        for link in caps:
            for cap in self.body:
                out[i] = capsule_distance(link.a, link.b, self.radius, cap.a, cap.b, cap.radius,
                                          self._wa, self._wb)  # fmt: skip
                i += 1
        return out

    def smallest(self, q: FloatArray) -> float:
        """The smallest surface distance (m) of the moved links from the body at ``q``."""
        return float(np.min(self.distances(q)))

    def nearest(self, q: FloatArray) -> tuple[float, str, str]:
        """:meth:`smallest` with that link's and body capsule's names."""
        d = self.distances(q)
        i = int(np.argmin(d))
        link, cap = divmod(i, len(self.body))
        return float(d[i]), self.links[link].name, self.body[cap].name


def mount_clearance(arm: ArmModel, mount: Mount, q: FloatArray,
                    height: float = REFERENCE_HEIGHT) -> tuple[float, str, str]:  # fmt: skip
    """The smallest surface distance (m) of the links the mount places (:data:`~sracomp.body.
    arm_shape.MOUNT_SWING`) from the standard body's head sweep and neck at joints ``q``, with
    that link's and body capsule's names: no posture changes it, so a mount that puts them
    nearer than the clearance asked is the mount's problem, said when the arm is built. The
    trunk and the support are left out: the mount sits on them."""
    body = [c for c in standard_body(height, arm_side=mount.side, mount_p_hb=mount.p_hb)
            if c.part in ("head", "neck")]  # fmt: skip
    links = [k for k in arm_links(arm) if k.mount_placed]
    if not links:
        return float("inf"), "", ""
    keep = KeepClear(arm, mount, 0.0, body, links)
    d = keep.distances(q).reshape(len(links), len(body))
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    return float(d[i, j]), links[i].name, body[j].name


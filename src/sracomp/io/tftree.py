"""A TF tree without ROS: the world pose of one frame from a chain of parent → child transforms.

Xsens' ROS 2 bridge (xsens_mvn_ros2) publishes its skeleton as a tree: ``world`` →
``skeleton_pelvis`` absolute, every other segment relative to its kinematic parent
(``skeleton_pelvis`` → ``skeleton_l5`` → ``skeleton_l3`` → ``skeleton_t12`` →
``skeleton_t8`` …), one message per transform, all of one update with one stamp. The ROS 1
bridge (and sracomp's players) publish ``world`` → ``skeleton_t8`` directly: a chain of one.
:class:`TfTree` holds the newest transform of every child and composes the chain of the frame
asked for, once every link of the chain carries the same update (stamps within
``STAMP_TOLERANCE``; static transforms count at any time). Used by the ROS 2 node and by the
bag reader alike.

Frames: each transform is the child's pose in its parent (position in m, quaternion w, x, y, z
— ROS messages order it x, y, z, w; callers reorder). Stamps in s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.spatial import FloatArray, quat_multiply, quat_normalize, quat_to_matrix

#: Links of one chain whose stamps differ by more than this (s) are not composed: they belong
#: to different updates (the bridge stamps every transform of an update alike).
STAMP_TOLERANCE = 1e-3
#: Longest chain followed (a loop in a malformed tree stops here).
MAX_DEPTH = 64


#: A frame's pose in the world: (stamp s, position m, quaternion w, x, y, z).
Found = tuple[float, FloatArray, FloatArray]


@dataclass(frozen=True)
class Link:
    """One transform: ``child``'s pose in ``parent`` at ``stamp``."""

    parent: str
    stamp: float
    p: FloatArray
    q: FloatArray
    static: bool = False


class TfTree:
    """The newest transform of every child frame, and chains composed from them."""

    def __init__(self, tolerance: float = STAMP_TOLERANCE) -> None:
        self.links: dict[str, Link] = {}
        self.tolerance = tolerance
        #: Counts the changes of the tree's shape (a new child, or a child's new parent), so
        #: that what depends on the shape alone is recomputed only when it changes.
        self.shape = 0

    @staticmethod
    def _name(frame: str) -> str:
        return frame.lstrip("/")

    def update(
        self,
        parent: str,
        child: str,
        stamp: float,
        p: FloatArray,
        q: FloatArray,
        static: bool = False,
    ) -> None:
        """Record ``child``'s pose in ``parent`` (replaces its older transform)."""
        child, parent = self._name(child), self._name(parent)
        old = self.links.get(child)
        if old is None or old.parent != parent:
            self.shape += 1
        self.links[child] = Link(
            parent, float(stamp), np.asarray(p, dtype=np.float64),
            np.asarray(q, dtype=np.float64), static,
        )  # fmt: skip

    def frames(self) -> list[str]:
        """Every frame seen, parents and children, sorted (for error messages)."""
        names = set(self.links) | {link.parent for link in self.links.values()}
        return sorted(names)

    def chain(self, world: str, frame: str) -> list[str] | None:
        """The frames from ``frame`` up to (not including) ``world``, or None when the tree
        does not (yet) connect them."""
        world, frame = self._name(world), self._name(frame)
        out: list[str] = []
        node = frame
        while node != world:
            link = self.links.get(node)
            if link is None or len(out) >= MAX_DEPTH:
                return None
            out.append(node)
            node = link.parent
        return out

    def lookup(self, world: str, frame: str) -> Found | None:
        """``frame``'s pose in ``world`` as (stamp s, position m, quaternion w, x, y, z), or
        None while the chain is incomplete or its links are of different updates. The stamp is
        the newest non-static link's (a fully static chain has stamp 0)."""
        return self.lookup_many(world, [frame])[0]

    def lookup_many(self, world: str, frames: list[str]) -> list[Found | None]:
        """:meth:`lookup` of each of ``frames``, the chains they share composed once."""
        composed: dict[str, tuple[FloatArray, FloatArray]] = {}  # frame → its pose in world
        out: list[Found | None] = []
        for frame in frames:
            names = self.chain(world, frame)
            if not names:
                out.append(None)
                continue
            links = [self.links[n] for n in names]
            stamps = [link.stamp for link in links if not link.static]
            stamp = max(stamps) if stamps else 0.0
            if stamps and stamp - min(stamps) > self.tolerance:
                out.append(None)
                continue
            p, q = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
            for name, link in zip(reversed(names), reversed(links), strict=True):
                if name in composed:  # world → … → name, already composed for another frame
                    p, q = composed[name]
                    continue
                p = p + quat_to_matrix(q) @ link.p  # x_world = p + R x_parent
                q = quat_multiply(q, link.q)
                composed[name] = (p, q)
            out.append((stamp, p, quat_normalize(q)))
        return out


def relative_to_parents(
    p: FloatArray, q: FloatArray, parents: list[int]
) -> tuple[FloatArray, FloatArray]:
    """Every segment's pose in its parent's frame, from the world poses (the inverse of
    :meth:`TfTree.lookup`): ``p`` (n, 3) m and ``q`` (n, 4) w, x, y, z in the world;
    ``parents[i]`` the index of segment i's parent, −1 for a root (kept in the world).
    p_rel = R_parentᵀ (p − p_parent), q_rel = q_parent* ⊗ q."""
    p_rel = np.array(p, dtype=np.float64)
    q_rel = np.array(q, dtype=np.float64)
    for i, j in enumerate(parents):
        if j < 0:
            continue
        p_rel[i] = quat_to_matrix(q[j]).T @ (p[i] - p[j])
        q_rel[i] = quat_multiply(q[j] * np.array([1.0, -1.0, -1.0, -1.0]), q[i])
    return p_rel, q_rel

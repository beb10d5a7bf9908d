"""The TF tree (sracomp.io.tftree) against poses composed by hand with homogeneous matrices."""

from __future__ import annotations

import numpy as np

from sracomp.io.tftree import TfTree, relative_to_parents
from sracomp.spatial import quat_to_matrix


def random_pose(rng):
    q = rng.normal(size=4)
    return rng.normal(size=3), q / np.linalg.norm(q)


def homogeneous(p, q):
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = quat_to_matrix(q), p
    return m


def test_chain_composes_like_matrices():
    rng = np.random.default_rng(3)
    tree = TfTree()
    links = [("world", "a"), ("a", "b"), ("b", "c"), ("c", "d")]
    total = np.eye(4)
    for parent, child in links:
        p, q = random_pose(rng)
        tree.update(parent, child, 5.0, p, q)
        total = total @ homogeneous(p, q)  # world_T_d = world_T_a a_T_b b_T_c c_T_d
    stamp, p, q = tree.lookup("world", "d")
    assert stamp == 5.0
    assert np.allclose(p, total[:3, 3], atol=1e-12)
    assert np.allclose(quat_to_matrix(q), total[:3, :3], atol=1e-12)


def test_links_of_different_updates_are_not_mixed():
    tree = TfTree()
    tree.update("world", "a", 1.00, [1, 0, 0], [1, 0, 0, 0])
    tree.update("a", "b", 1.01, [0, 1, 0], [1, 0, 0, 0])
    assert tree.lookup("world", "b") is None  # a is still of the older update
    tree.update("world", "a", 1.01, [2, 0, 0], [1, 0, 0, 0])
    stamp, p, _ = tree.lookup("world", "b")
    assert stamp == 1.01 and np.allclose(p, [2, 1, 0])
    tree.update("world", "mount", 0.0, [0, 0, 1], [1, 0, 0, 0], static=True)
    tree.update("mount", "x", 7.0, [0, 0, 1], [1, 0, 0, 0])
    assert np.allclose(tree.lookup("world", "x")[1], [0, 0, 2])  # a static link counts always


def test_unconnected_and_looping_trees():
    tree = TfTree()
    tree.update("odom", "a", 1.0, [0, 0, 0], [1, 0, 0, 0])
    assert tree.lookup("world", "a") is None
    tree.update("a", "odom", 1.0, [0, 0, 0], [1, 0, 0, 0])  # a loop: a → odom → a
    assert tree.lookup("world", "a") is None
    assert tree.frames() == ["a", "odom"]


def test_relative_to_parents_inverts_the_composition():
    rng = np.random.default_rng(4)
    parents = [-1, 0, 1, 1, 3]
    poses = [random_pose(rng) for _ in parents]
    p = np.array([x[0] for x in poses])
    q = np.array([x[1] for x in poses])
    p_rel, q_rel = relative_to_parents(p, q, parents)
    tree = TfTree()
    for i, j in enumerate(parents):
        tree.update("world" if j < 0 else f"s{j}", f"s{i}", 2.0, p_rel[i], q_rel[i])
    for i in range(len(parents)):
        _, pi, qi = tree.lookup("world", f"s{i}")
        assert np.allclose(pi, p[i], atol=1e-12)
        assert np.allclose(quat_to_matrix(qi), quat_to_matrix(q[i]), atol=1e-12)
    # and by hand for one link: s2 in s1 = (world_T_s1)^-1 world_T_s2
    rel = np.linalg.inv(homogeneous(p[1], q[1])) @ homogeneous(p[2], q[2])
    assert np.allclose(p_rel[2], rel[:3, 3]) and np.allclose(quat_to_matrix(q_rel[2]), rel[:3, :3])


def test_many_frames_of_one_tree_against_matrices_with_a_stale_branch_refused():
    """A branching tree (world → a → b → {c, d → e}): each frame's pose in one call equals the
    product of its chain's homogeneous matrices; a branch with a link of another update is
    None while the others are still found; the tree's shape count moves only when a child
    appears or changes parent."""
    rng = np.random.default_rng(5)
    tree = TfTree()
    links = {"a": "world", "b": "a", "c": "b", "d": "b", "e": "d"}
    pose = {}
    for child, parent in links.items():
        pose[child] = random_pose(rng)
        tree.update(parent, child, 2.0, *pose[child])
    shape = tree.shape
    tree.update("b", "c", 2.0, *pose["c"])  # the same link again: the same shape
    assert tree.shape == shape

    def world_of(frame):
        m = np.eye(4)
        chain = []
        while frame != "world":
            chain.append(frame)
            frame = links[frame]
        for f in reversed(chain):
            m = m @ homogeneous(*pose[f])
        return m

    found = tree.lookup_many("world", ["c", "e", "a", "world", "nowhere"])
    for frame, got in zip(["c", "e", "a"], found[:3], strict=True):
        want = world_of(frame)
        assert got[0] == 2.0 and np.allclose(got[1], want[:3, 3], atol=1e-12)
        assert np.allclose(quat_to_matrix(got[2]), want[:3, :3], atol=1e-12)
    assert found[3] is None and found[4] is None
    tree.update("d", "e", 2.5, *pose["e"])  # e of a later update than its chain
    stale = tree.lookup_many("world", ["e", "c"])
    assert stale[0] is None and stale[1] is not None
    tree.update("a", "e", 2.0, *pose["e"])  # e moves to another parent: a new shape
    assert tree.shape == shape + 1

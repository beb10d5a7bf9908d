"""The bounded damped least squares IK against forward kinematics (Pinocchio's FK of a known
posture is the ground truth: the target is where that posture puts the EE)."""

from __future__ import annotations

import numpy as np
import pytest

from sracomp.kinematics.ik import dls_ik
from sracomp.spatial import rotation_angle_between


def _truth(arm, rng):
    lo, hi = arm.limits.search_box()
    q_true = rng.uniform(0.8 * lo + 0.2 * hi, 0.2 * lo + 0.8 * hi)
    return q_true, (lo, hi)


@pytest.mark.parametrize("seed", range(4))
def test_pose_target_is_reached_from_a_nearby_start(gen3lite, seed):
    rng = np.random.default_rng(seed)
    q_true, bounds = _truth(gen3lite, rng)
    p, r = gen3lite.fk(q_true)
    start = q_true + rng.uniform(-0.3, 0.3, gen3lite.n)
    q = dls_ik(gen3lite, gen3lite.workspace(), start, p, bounds, target_r=r, position_weight=100.0)
    p_q, r_q = gen3lite.fk(q)
    assert np.linalg.norm(p_q - p) < 1e-6  # m
    assert rotation_angle_between(r_q, r) < 1e-5  # rad: the rotation error's sign is right
    assert np.all(q >= bounds[0]) and np.all(q <= bounds[1])


@pytest.mark.parametrize("seed", range(4))
def test_position_target_is_reached_and_the_orientation_left_free(panda, seed):
    rng = np.random.default_rng(10 + seed)
    q_true, bounds = _truth(panda, rng)
    p, _ = panda.fk(q_true)
    start = q_true + rng.uniform(-0.4, 0.4, panda.n)
    q = dls_ik(panda, panda.workspace(), start, p, bounds)
    assert np.linalg.norm(panda.fk(q)[0] - p) < 1e-6


def test_a_joint_held_on_its_bound_still_lets_the_others_reach(gen3lite):
    """The target's posture has joint 1 exactly on the (narrowed) upper bound and the start
    pushes it outwards: the step must go on with the other joints, never leave the box."""
    rng = np.random.default_rng(3)
    q_true, (lo, hi) = _truth(gen3lite, rng)
    hi = hi.copy()
    hi[1] = q_true[1]
    p, r = gen3lite.fk(q_true)
    start = q_true + np.array([0.2, 0.0, -0.2, 0.2, -0.2, 0.2])
    q = dls_ik(gen3lite, gen3lite.workspace(), start, p, (lo, hi), target_r=r,
               position_weight=100.0)  # fmt: skip
    assert q[1] <= hi[1]
    p_q, r_q = gen3lite.fk(q)
    assert np.linalg.norm(p_q - p) < 1e-5 and rotation_angle_between(r_q, r) < 1e-4


def test_an_unreachable_target_ends_within_the_bounds_and_no_nearer_than_the_reach(gen3lite):
    lo, hi = gen3lite.limits.search_box()
    q0 = 0.5 * (lo + hi)
    far = np.array([3.0, 0.0, 0.0])  # m: four times the arm's reach
    q = dls_ik(gen3lite, gen3lite.workspace(), q0, far, (lo, hi))
    assert np.all(q >= lo) and np.all(q <= hi)
    assert np.linalg.norm(gen3lite.fk(q)[0] - far) > 2.0

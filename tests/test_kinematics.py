"""Arm model: FK and Jacobian in Σ_B against finite differences and Pinocchio, limits, URDFs."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from conftest import random_q
from sracomp.errors import RobotModelError, UnknownNameError
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.posture import default_target, working_configuration
from sracomp.spatial import rotation_angle_between, rpy_to_matrix

ROBOTS = Path(__file__).resolve().parents[1] / "src/sracomp/kinematics/robots"


def fd_jacobian(arm: ArmModel, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of FK: linear rows from positions, angular rows from R Rᵀ."""
    jac = np.zeros((6, arm.n))
    for i in range(arm.n):
        dq = np.zeros(arm.n)
        dq[i] = h
        p1, r1 = arm.fk(q + dq)
        p0, r0 = arm.fk(q - dq)
        jac[:3, i] = (p1 - p0) / (2 * h)
        w = (r1 - r0) / (2 * h) @ arm.fk(q)[1].T  # skew(ω)
        jac[3:, i] = (w[2, 1], w[0, 2], w[1, 0])
    return jac


@pytest.mark.parametrize("name", ["gen3lite", "panda"])
def test_jacobian_matches_finite_differences(name, rng):
    arm = ArmModel.builtin(name)
    for _ in range(20):
        q = random_q(arm, rng)
        assert np.allclose(arm.jacobian(q), fd_jacobian(arm, q), atol=1e-7)


def test_gen3lite_matches_published_geometry(gen3lite):
    """At q = 0 every joint offset stacks up: the tool is straight above the base."""
    p, r = gen3lite.fk(np.zeros(6))
    z = 0.12825 + 0.115 + 0.28 + 0.14 + 0.105 + 0.105 + 0.13  # J1..J6 legs and the tool
    assert p == pytest.approx([0.0285 + 0.0285, -0.03 + 0.02, z], abs=1e-9)
    assert rotation_angle_between(r, np.eye(3)) < 1e-9
    assert gen3lite.n == 6
    assert gen3lite.limits.upper == pytest.approx([2.76] * 3 + [2.67] * 3)
    assert gen3lite.limits.velocity == pytest.approx([1.6] * 5 + [3.2])
    assert sum(gen3lite.masses) == pytest.approx(5.0, abs=0.01)


def test_fk_agrees_with_pinocchio_directly(rng):
    model = pin.buildModelFromUrdf(str(ROBOTS / "panda.urdf"))
    data = model.createData()
    arm = ArmModel.builtin("panda")
    fid = model.getFrameId("panda_link8")
    for _ in range(10):
        q = random_q(arm, rng)
        pin.framesForwardKinematics(model, data, q)
        p, r = arm.fk(q)
        assert np.allclose(p, data.oMf[fid].translation)
        assert np.allclose(r, data.oMf[fid].rotation)


def _wrapped_urdf(tmp_path: Path, xyz: str, rpy: str) -> Path:
    """gen3lite below an extra root link 'world' at an arbitrary pose, plus a gripper finger."""
    text = (ROBOTS / "gen3lite.urdf").read_text()
    extra = (
        '<link name="world"/>'
        f'<joint name="mount_joint" type="fixed"><parent link="world"/><child link="base_link"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/></joint>'
        '<link name="finger"/>'
        '<joint name="finger_joint" type="prismatic"><parent link="end_effector_link"/>'
        '<child link="finger"/><origin xyz="0 0.02 0.1"/><axis xyz="0 1 0"/>'
        '<limit lower="0" upper="0.04" velocity="0.1" effort="1"/></joint>'
    )
    text = text.replace('<link name="base_link"/>', '<link name="base_link"/>' + extra)
    path = tmp_path / "wrapped.urdf"
    path.write_text(text)
    return path


def test_jacobian_is_expressed_in_base_frame(tmp_path, gen3lite, rng):
    """A base frame that is not the URDF root gives the same Σ_B quantities as the bare arm."""
    path = _wrapped_urdf(tmp_path, "0.3 -0.2 1.1", "0.4 -0.3 1.2")
    arm = ArmModel(path, "base_link", "tool_frame")
    assert arm.n == 6  # the finger joint is locked
    assert arm.joint_names == gen3lite.joint_names
    for _ in range(10):
        q = random_q(arm, rng)
        p, r = arm.fk(q)
        p0, r0 = gen3lite.fk(q)
        assert np.allclose(p, p0) and np.allclose(r, r0)
        assert np.allclose(arm.jacobian(q), gen3lite.jacobian(q))
    # and expressed in the root instead, it differs by the mount rotation
    root = ArmModel(path, "world", "tool_frame")
    q = random_q(arm, rng)
    rot = rpy_to_matrix(0.4, -0.3, 1.2)
    assert np.allclose(root.jacobian(q)[:3], rot @ gen3lite.jacobian(q)[:3])


def test_continuous_joints_are_unbounded(tmp_path, rng):
    text = (ROBOTS / "panda.urdf").read_text()
    text = re.sub(r'(<joint name="panda_joint[17]") type="revolute"', r'\1 type="continuous"', text)
    path = tmp_path / "panda_cont.urdf"
    path.write_text(text)
    arm = ArmModel(path, "panda_link0", "panda_link8")
    ref = ArmModel.builtin("panda")
    assert arm.n == 7
    assert math.isinf(arm.limits.upper[0]) and math.isinf(arm.limits.lower[6])
    assert arm.limits.upper[1] == pytest.approx(1.7628)
    q = random_q(ref, rng)
    q[0] = 7.0  # beyond 2π: fine for a continuous joint
    assert np.allclose(arm.jacobian(q), ref.jacobian(q))


def test_limit_override(gen3lite):
    slow = gen3lite.with_limits(velocity=0.1)
    assert np.all(slow.limits.velocity == 0.1)
    assert np.all(gen3lite.limits.velocity >= 1.6)  # the original is untouched
    assert ArmModel.load("gen3lite", velocity_limit=0.5).limits.velocity == pytest.approx([0.5] * 6)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"urdf": "/nonexistent/arm.urdf"}, "URDF not found"),
        ({"ee_frame": "no_such_link"}, "unknown EE frame 'no_such_link'"),
        ({"base_frame": "nope"}, "unknown base frame 'nope'"),
        ({"base_frame": "tool_frame", "ee_frame": "base_link"}, "not on a chain below"),
    ],
)
def test_bad_robot_descriptions(kwargs, message):
    args = {"urdf": ROBOTS / "gen3lite.urdf", "base_frame": "base_link", "ee_frame": "tool_frame"}
    args.update(kwargs)
    with pytest.raises(RobotModelError, match=re.escape(message)):
        ArmModel(args.pop("urdf"), **args)


def test_bad_urdf_files(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'>")
    with pytest.raises(RobotModelError, match="not valid XML"):
        ArmModel(bad)
    novel = tmp_path / "novel.urdf"
    novel.write_text(
        '<robot name="r"><link name="a"/><link name="b"/>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="0"/></joint></robot>'
    )
    with pytest.raises(RobotModelError, match="no velocity limit"):
        ArmModel(novel)
    assert ArmModel(novel, velocity_limit=1.0).n == 1
    with pytest.raises(UnknownNameError):
        ArmModel.load("kuka")


@pytest.mark.parametrize("name", ["gen3lite", "panda"])
@pytest.mark.parametrize("side", ["right", "left"])
def test_working_configuration(name, side):
    """q0 puts the EE 0.35–0.45 m in front of the chest, away from singularities and limits."""
    arm = ArmModel.builtin(name)
    mount = Mount.preset(side)
    q0 = working_configuration(arm, mount)
    p_b, _ = arm.fk(q0)
    p_h = mount.p_hb + mount.r_hb @ p_b
    assert 0.35 <= p_h[0] <= 0.45
    assert np.allclose(p_h, default_target(mount), atol=1e-5)
    assert np.sign(p_h[1]) == (1 if side == "left" else -1)
    jac = arm.jacobian(q0)
    assert np.linalg.svd(jac[:3], compute_uv=False)[-1] > 0.1  # m/rad, far from singular
    assert np.linalg.svd(jac[[0, 1, 2, 4, 5]], compute_uv=False)[-1] > 0.1
    margin = np.minimum(q0 - arm.limits.lower, arm.limits.upper - q0)
    assert np.all(margin >= 0.15)


def test_mount_presets():
    right, left = Mount.preset("right"), Mount.preset("left")
    assert right.p_hb[1] < 0 < left.p_hb[1]
    assert np.allclose(right.r_hb, np.eye(3))  # P2: same orientation as the torso
    shifted = Mount.preset("right", offset=(0.01, 0.0, -0.02))
    assert np.allclose(shifted.p_hb - right.p_hb, [0.01, 0.0, -0.02])
    p_b, r_b = right.base_in_world(np.array([1.0, 2.0, 3.0]), rpy_to_matrix(0, 0, math.pi / 2))
    assert np.allclose(p_b, [1.0 + 0.18, 2.0 - 0.05, 3.2])
    assert np.allclose(r_b, rpy_to_matrix(0, 0, math.pi / 2))


def test_an_arm_pickles_as_its_recipe(rng):
    """A process pool's worker gets the same arm: same joints, overridden limits and kinematics."""
    import pickle

    arm = ArmModel.builtin("panda").with_limits(velocity=0.5, acceleration=3.0)
    copy = pickle.loads(pickle.dumps(arm))
    assert copy.name == arm.name and copy.joint_names == arm.joint_names
    assert copy.base_frame == arm.base_frame and copy.ee_frame == arm.ee_frame
    for field in ("lower", "upper", "velocity", "acceleration"):
        np.testing.assert_array_equal(getattr(copy.limits, field), getattr(arm.limits, field))
    q = rng.uniform(arm.limits.lower, arm.limits.upper)
    np.testing.assert_array_equal(copy.jacobian(q), arm.jacobian(q))

"""Frames the controller must get right, each against independent maths (SciPy's rotations,
Pinocchio's log3/exp3, plain vector algebra) with nothing at the identity: a rotated mount,
a home frame turned 45°, a torso turned 0.5 rad since homing, an asymmetric RJM release.

Each pins a mutation of tests/mutation_check.py: Δε rotated by R_B^{H,t0} instead of its
transpose, the mount's R_B^H transposed in the controller, the refined R_I^{H,t0} not
transposed, RJM's release hysteresis inverted.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from sracomp.compensation import state
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.compensation.solvers import choose_release
from sracomp.kinematics.mount import Mount
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial.kernels import quat_log, rotate_by


def wxyz(rot: Rotation) -> np.ndarray:
    x, y, z, w = rot.as_quat()
    q = np.array([w, x, y, z])
    return q if w >= 0 else -q


#: A mount turned about all three axes (R_B^H far from the identity).
MOUNT_ROT = Rotation.from_euler("xyz", [0.6, -0.4, 1.1])
HOME_ROT = Rotation.from_euler("z", math.radians(45.0))  # the wearer faces 45° at homing
TURN = Rotation.from_rotvec([0.2, -0.3, 0.36])  # 0.5 rad since homing (about a tilted axis)


@pytest.fixture(scope="module")
def rotated(setup):
    mount = Mount(np.array([0.05, -0.2, 0.1]), MOUNT_ROT.as_matrix(), "right")
    return setup.arm, mount, np.asarray(setup.q0, dtype=np.float64)


def ee_world(arm, mount: Mount, p_h, r_h: Rotation, q) -> tuple[np.ndarray, Rotation]:
    """The EE pose in Σ_I by plain composition: p_H + R_H (p_HB + R_HB p_E), R_H R_HB R_E."""
    p_e, r_e = arm.fk(q)
    p = p_h + r_h.apply(mount.p_hb + mount.r_hb @ p_e)
    return p, r_h * Rotation.from_matrix(mount.r_hb @ r_e)


def test_home_minus_current_in_the_home_frame_with_a_rotated_mount(rotated):
    """Δp_E = R_H,t0ᵀ (p_E,home − p_E,now) in Σ_H,t0 and Δε = the vector part of the world
    error R_d R_cᵀ, expressed in the current base frame (R_H R_HB)ᵀ — the paper's Section IV-B
    composed by hand, with the torso 0.5 rad turned and 4 cm moved since a homing at 45°."""
    arm, mount, q0 = rotated
    cfg = ControllerConfig(solver="rjm", rotation=True, estimator="fd",
                           acceleration_limits=False)  # fmt: skip
    ctl = CompensationController(arm, mount, cfg)
    p0 = np.array([0.3, -0.1, 1.3])
    ctl.reset(TorsoSample(0.0, p0, wxyz(HOME_ROT)), q0)
    r_now = TURN * HOME_ROT
    p_now = p0 + np.array([0.03, -0.02, 0.015])
    q = q0 + np.array([0.05, -0.04, 0.03, 0.02, -0.05, 0.04])[: arm.n]
    ctl.step(TorsoSample(0.05, p_now, wxyz(r_now)), q, 0.05)
    p_home, r_home = ee_world(arm, mount, p0, HOME_ROT, q0)
    p_cur, r_cur = ee_world(arm, mount, p_now, r_now, q)
    assert ctl.dp_e == pytest.approx(HOME_ROT.inv().apply(p_home - p_cur), abs=1e-9)
    err = wxyz(r_home * r_cur.inv())[1:]  # world-frame vector part, η ≥ 0
    base_now = r_now * Rotation.from_matrix(mount.r_hb)
    assert ctl.d_eps == pytest.approx(base_now.inv().apply(err), abs=1e-9)
    assert np.linalg.norm(err) > 0.05  # the case is not degenerate


def test_the_refined_home_frame_stays_the_transpose_of_the_home_orientation(rotated):
    """Refinement averages still samples into the home pose; R_I^{H,t0} must stay the
    transpose of the averaged orientation (a home at 45°: R ≠ Rᵀ), and a 5 cm walk afterwards
    is then seen as 5 cm along the walked direction in Σ_H,t0."""
    arm, mount, q0 = rotated
    cfg = ControllerConfig(solver="rjm", estimator="fd", home_refine=True,
                           acceleration_limits=False)  # fmt: skip
    ctl = CompensationController(arm, mount, cfg)
    p0 = np.array([0.3, -0.1, 1.3])
    ctl.reset(TorsoSample(0.0, p0, wxyz(HOME_ROT)), q0)
    for k in range(1, 6):  # still: refined, the orientation average stays HOME_ROT
        ctl.step(TorsoSample(k / 60, p0, wxyz(HOME_ROT)), q0, k / 60)
    assert ctl.home.r_i_h0 == pytest.approx(HOME_ROT.as_matrix().T, abs=1e-12)
    walk = np.array([0.05, 0.0, 0.0])
    ctl.step(TorsoSample(0.2, p0 + walk, wxyz(HOME_ROT)), q0, 0.2)
    # the EE (joints unchanged) moved with the torso: home minus current is −walk, in Σ_H,t0
    assert ctl.dp_e == pytest.approx(-HOME_ROT.inv().apply(walk), abs=1e-9)


def test_rjm_release_hysteresis_keeps_the_axis_unless_another_is_clearly_better(gen3lite):
    """Released x, switching margin 1.2: an axis better by less than the margin keeps x; one
    better by more takes over (σ_min of each reduced Jacobian from numpy's SVD)."""
    rng = np.random.default_rng(11)
    work = state.work(gen3lite.n)[0]
    found = {"keep": None, "switch": None}
    for _ in range(400):
        q = rng.uniform(gen3lite.limits.lower, gen3lite.limits.upper)
        q = np.clip(q, -3.0, 3.0)
        jac = gen3lite.jacobian(q)
        sig = [np.linalg.svd(jac[[0, 1, 2] + [3 + k for k in range(3) if k != a]],
                             compute_uv=False)[-1] for a in range(3)]  # fmt: skip
        ratio = max(sig[1], sig[2]) / sig[0]
        if 1.02 < ratio < 1.18 and found["keep"] is None:
            found["keep"] = jac
        elif ratio > 1.3 and found["switch"] is None:
            found["switch"] = (jac, 1 + int(sig[2] > sig[1]))
        if all(v is not None for v in found.values()):
            break
    assert all(v is not None for v in found.values())
    rows = np.array([0, 1, 2, 4, 5])  # x released
    assert choose_release(found["keep"], rows, True, 1.2, work) == 0
    assert tuple(rows) == (0, 1, 2, 4, 5)
    jac, best = found["switch"]
    assert choose_release(jac, rows, True, 1.2, work) == best
    assert 3 + best not in rows[3:]


unit = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=4, max_size=4).filter(
    lambda v: np.linalg.norm(v) > 0.1
)
rotvec = st.lists(st.floats(-3.0, 3.0, allow_nan=False), min_size=3, max_size=3).filter(
    lambda v: np.linalg.norm(v) < math.pi - 1e-3
)


@settings(max_examples=200, deadline=None)
@given(unit)
def test_quat_log_is_pinocchios_log3(v):
    q = np.asarray(v) / np.linalg.norm(v)
    out = np.zeros(3)
    quat_log(q, out)
    r = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    expected = pin.log3(r)
    if math.pi - np.linalg.norm(expected) > 1e-6:  # away from the ±π ambiguity
        assert out == pytest.approx(expected, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(rotvec, unit)
def test_rotate_by_is_pinocchios_exp3_applied_on_the_left(rv, v):
    q = np.asarray(v) / np.linalg.norm(v)
    out, tmp = np.zeros(4), np.zeros(4)
    rotate_by(q, np.asarray(rv, dtype=np.float64), out, tmp)
    r_q = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    expected = pin.exp3(np.asarray(rv, dtype=np.float64)) @ r_q
    got = Rotation.from_quat([out[1], out[2], out[3], out[0]]).as_matrix()
    assert got == pytest.approx(expected, abs=1e-9)
    assert out[0] >= 0.0 and np.linalg.norm(out) == pytest.approx(1.0, abs=1e-12)

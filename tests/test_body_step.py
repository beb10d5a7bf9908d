"""The measured segments' kernel of the control step (sracomp.compensation.body_step, issue 37):
the parts' ends enter the guard in the URDF root frame, at the velocity they move with, checked
against independent maths (scipy's rotations, the mount's own point transform, finite
differences of the ground truth)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import Constant
from sracomp.body.arm_shape import arm_links
from sracomp.body.keep_clear import KeepClear
from sracomp.compensation.body_step import BODY_HISTORY, BODY_VELOCITY_WINDOW
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.compensation.keep_clear import caps_to_root, root_affine, root_points
from sracomp.motion.trajectory import BODY_SEGMENTS, TorsoSample

TORSO = np.array([0.3, -0.2, 1.3])
#: The torso turned 40° about a tilted axis: a transposed R_H moves the parts elsewhere.
TURN = Rotation.from_rotvec(np.radians(40.0) * np.array([0.3, -0.5, 0.8]) / np.linalg.norm(
    [0.3, -0.5, 0.8]))
HAND = BODY_SEGMENTS.index("RightHand")
FOREARM = BODY_SEGMENTS.index("RightForeArm")
VELOCITY = np.array([0.2, -0.25, 0.1])  # the hand's and forearm's, m/s in Σ_I


def _controller(setup, dt):
    arm, mount = setup.arm, setup.mount
    config = ControllerConfig(solver="hqp", dt=dt, keep_clear=True)
    links = [k for k in arm_links(arm) if not k.mount_placed]
    c = CompensationController(arm, mount, config, body=KeepClear(arm, mount, 0.05, [], links))
    c.solver = Constant(np.zeros(arm.n))  # the arm stands still: only the guard is looked at
    return c


def _sample(t):
    """The turned torso still at TORSO; the right forearm and hand 0.5 m in front of it (Σ_H)
    moving at VELOCITY in Σ_I from t = 0."""
    r_h = TURN.as_matrix()
    seg = np.full((len(BODY_SEGMENTS), 3), np.nan)
    seg[FOREARM] = TORSO + r_h @ np.array([0.5, -0.3, 0.1]) + VELOCITY * t
    seg[HAND] = TORSO + r_h @ np.array([0.5, -0.3, -0.15]) + VELOCITY * t
    w, x, y, z = TURN.as_quat()[[3, 0, 1, 2]]
    return TorsoSample(t, TORSO.copy(), np.array([w, x, y, z]), segments=seg)


def _wrist_in_root(setup, t):
    """The ground truth: the wrist's origin in the root frame, R_Hᵀ (x − p_H) (scipy) carried
    by the mount's point transform."""
    local = TURN.as_matrix().T @ (_sample(t).segments[HAND] - TORSO)
    return root_points(setup.arm, setup.mount, local)


@pytest.mark.parametrize("rate", [60.0, 1000.0])
def test_a_measured_hand_enters_the_guard_where_it_is_at_the_speed_it_moves(setup, rate):
    """At 60 Hz and at 1 kHz (the history ring wraps: 0.1 s is 100 samples, the ring 64) the
    hand's slot holds the wrist where the ground truth puts it, and its end's velocity is the
    ground truth's finite difference over the window (zero on the first sample, no history)."""
    dt = 1.0 / rate
    assert BODY_VELOCITY_WINDOW * rate > BODY_HISTORY or rate < 100
    c = _controller(setup, dt)
    q = setup.q0.copy()
    c.reset(_sample(0.0), q)
    gd = c._guard[0]  # the guard: what the dampers read
    slot = len(c.body.body) + 4  # measured right hand (MEASURED_PARTS order)
    steps = int(0.3 * rate)
    for k in range(1, steps):
        c.step(_sample(k * dt), q)
        assert not c.status.halted
        assert gd.b_on[slot] == 1
        np.testing.assert_allclose(gd.b_a[slot], _wrist_in_root(setup, k * dt), atol=1e-12)
        truth = (_wrist_in_root(setup, k * dt + 1e-3) - _wrist_in_root(setup, k * dt)) / 1e-3
        if k == 1:
            np.testing.assert_array_equal(gd.b_va[slot], 0.0)
        else:
            np.testing.assert_allclose(gd.b_va[slot], truth, atol=1e-9)


def test_the_root_frames_affine_map_is_the_mounts_point_transform(setup, rng):
    arm, mount = setup.arm, setup.mount
    caps = rng.normal(size=(8, 7))
    caps[3] = np.nan
    out = np.empty_like(caps)
    caps_to_root(caps, *root_affine(arm, mount), out)
    np.testing.assert_allclose(out[:, :3], root_points(arm, mount, caps[:, :3]), atol=1e-12)
    np.testing.assert_allclose(out[:, 3:6], root_points(arm, mount, caps[:, 3:6]), atol=1e-12)
    np.testing.assert_array_equal(out[:, 6], caps[:, 6])
    assert np.isnan(out[3]).all()

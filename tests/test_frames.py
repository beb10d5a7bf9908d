"""Section IV-B quantities (the step's `correction` and `base_twist` kernels) against
hand-computed cases, including a non-identity home."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sracomp.compensation import state
from sracomp.compensation.frames import (
    HomeFrame,
    base_twist,
    correction,
    set_geometry,
    set_home,
)
from sracomp.spatial import quat_from_axis_angle, quat_to_matrix

Z = np.array([0.0, 0.0, 1.0])
ID = np.array([1.0, 0.0, 0.0, 0.0])


def home_facing_y(p_e0=(0.4, 0.0, -0.2), q_e0=(1.0, 0.0, 0.0, 0.0)) -> HomeFrame:
    """Home torso at (1, 2, 1.3) turned 90° left: its x axis (forward) is the world's +y."""
    q_h0 = quat_from_axis_angle(Z, math.pi / 2)
    return HomeFrame.capture(
        0.0, np.array([1.0, 2.0, 1.3]), q_h0, np.array(p_e0), quat_to_matrix(np.array(q_e0))
    )


def geometry(home, r_hb, p_hb):
    g = state.geometry()[0]
    set_geometry(g, r_hb, p_hb, np.eye(3), np.zeros(3))
    set_home(g, home)
    return g


def corr(home, p_h, q_h, p_e, rot_e=None, r_hb=None, p_hb=None, rotation=0):
    """Δp_E (Σ_H,t0), R_B^{H,t0}, Δε (Σ_B) from the kernel (identity mount by default)."""
    rot_e = np.eye(3) if rot_e is None else rot_e
    r_hb = np.eye(3) if r_hb is None else r_hb
    p_hb = np.zeros(3) if p_hb is None else p_hb
    g = geometry(home, r_hb, p_hb)
    dp_e, r_b0, d_eps = np.zeros(3), np.zeros((3, 3)), np.zeros(3)
    correction(g, rotation, np.asarray(p_h, float), np.asarray(q_h, float),
               np.asarray(p_e, float), np.asarray(rot_e, float), dp_e, r_b0, d_eps,
               state.work(6)[0])  # fmt: skip
    return dp_e, r_b0, d_eps


def test_delta_p_h_non_identity_home():
    home = home_facing_y()
    # the user steps 0.1 m forward (world +y) and squats 0.05 m; the arm does nothing
    p_h = np.array([1.0, 2.1, 1.25])
    dp_e, r_b0, _ = corr(home, p_h, home.q_h0, home.p_e0_b)
    # home minus current = (0, -0.1, +0.05) in Σ_I = (-0.1, 0, +0.05) in Σ_H,t0
    assert dp_e == pytest.approx([-0.1, 0.0, 0.05])
    assert r_b0 == pytest.approx(np.eye(3))  # P1: R_B^{H,t0} = R_HB


def test_base_velocity_is_rotated_into_home_then_base_frame():
    home = home_facing_y()
    g = geometry(home, np.eye(3), np.zeros(3))
    v_b, w_b = np.zeros(3), np.zeros(3)
    for v_h, want in (([0.0, 0.2, 0.0], [0.2, 0.0, 0.0]), ([0.3, 0.0, -0.1], [0.0, -0.3, -0.1])):
        base_twist(g, 0, home.q_h0, np.array(v_h), np.zeros(3), np.zeros(3), np.eye(3),
                   v_b, w_b, state.work(6)[0])  # fmt: skip
        assert v_b == pytest.approx(want) and w_b == pytest.approx([0, 0, 0])


def test_delta_p_e_zero_when_compensated():
    home = home_facing_y()
    p_h = np.array([1.0, 2.1, 1.25])  # 0.1 forward, 0.05 down
    # arm did nothing: EE displaced with the body, correction = (-0.1, 0, +0.05)
    assert corr(home, p_h, home.q_h0, [0.4, 0.0, -0.2])[0] == pytest.approx([-0.1, 0.0, 0.05])
    # arm pulled the EE back 0.1 and up 0.05 in Σ_B: the EE is where it was, no correction
    dp_e = corr(home, p_h, home.q_h0, [0.3, 0.0, -0.15])[0]
    assert dp_e == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)


def test_delta_p_e_with_rotated_mount():
    home = home_facing_y(p_e0=(0.1, 0.2, 0.3))
    r_hb = quat_to_matrix(quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), math.pi / 2))
    # R_B^H maps (x, y, z)_B -> (x, -z, y)_H; the torso has not moved
    assert corr(home, home.p_h0, home.q_h0, [0.1, 0.2, 0.3], r_hb=r_hb)[0] == pytest.approx(
        [0, 0, 0]
    )
    # the EE 0.05 further along y_B = z_H: the correction is -0.05 along z_H
    got = corr(home, home.p_h0, home.q_h0, [0.1, 0.25, 0.3], r_hb=r_hb)[0]
    assert got == pytest.approx([0.0, 0.0, -0.05])


def test_torso_rotation_moves_the_base_and_the_ee():
    home = HomeFrame.capture(0.0, np.zeros(3), ID, np.array([0.3, 0.0, 0.0]), np.eye(3))
    p_hb = np.array([0.0, -0.2, 0.0])
    q_turn = quat_from_axis_angle(Z, math.pi / 2)
    # the torso turned 90° left about its origin: the base went from (0, -0.2, 0) to
    # (0.2, 0, 0) and the EE (0.3 ahead of the base) from (0.3, -0.2, 0) to (0.2, 0.3, 0)
    dp_e, r_b0, _ = corr(home, np.zeros(3), q_turn, [0.3, 0, 0], p_hb=p_hb, rotation=1)
    assert dp_e == pytest.approx([0.3 - 0.2, -0.2 - 0.3, 0.0])
    assert r_b0 == pytest.approx(quat_to_matrix(q_turn))
    # under P1 the same torso pose is taken as unturned: no correction at all
    assert corr(home, np.zeros(3), q_turn, [0.3, 0, 0], p_hb=p_hb)[0] == pytest.approx([0, 0, 0])


def test_delta_eps():
    home = home_facing_y()
    # EE turned +10° about z_B: the error (desired ⊗ current⁻¹) is a −10° turn, Δε = −sin 5° z
    rot = quat_to_matrix(quat_from_axis_angle(Z, math.radians(10.0)))
    d_eps = corr(home, home.p_h0, home.q_h0, home.p_e0_b, rot)[2]
    assert d_eps == pytest.approx([0, 0, -math.sin(math.radians(5))])
    # non-identity desired orientation: error expressed in Σ_B
    x = np.array([1.0, 0.0, 0.0])
    h2 = home_facing_y(q_e0=quat_from_axis_angle(x, math.pi / 2))
    rot = quat_to_matrix(quat_from_axis_angle(x, math.pi / 2 + 0.2))
    assert corr(h2, h2.p_h0, h2.q_h0, h2.p_e0_b, rot)[2] == pytest.approx([-math.sin(0.1), 0, 0])
    assert corr(h2, h2.p_h0, h2.q_h0, h2.p_e0_b, quat_to_matrix(h2.q_e0_b))[2] == pytest.approx(
        [0, 0, 0], abs=1e-12
    )

"""Section IV-B quantities against hand-computed cases (including a non-identity home)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sracomp.compensation.frames import (
    HomeFrame,
    delta_p_b,
    delta_p_be,
    delta_p_e,
    delta_p_h,
    delta_q,
    ee_displacement,
    v_b,
)
from sracomp.spatial import quat_from_axis_angle, quat_to_matrix

Z = np.array([0.0, 0.0, 1.0])


def home_facing_y(p_e0=(0.4, 0.0, -0.2), q_e0=(1.0, 0.0, 0.0, 0.0)) -> HomeFrame:
    """Home torso at (1, 2, 1.3) turned 90° left: its x axis (forward) is the world's +y."""
    q_h0 = quat_from_axis_angle(Z, math.pi / 2)
    return HomeFrame.capture(
        0.0, np.array([1.0, 2.0, 1.3]), q_h0, np.array(p_e0), quat_to_matrix(np.array(q_e0))
    )


def test_delta_p_h_non_identity_home():
    home = home_facing_y()
    # the user steps 0.1 m forward (world +y) and squats 0.05 m
    p_h = np.array([1.0, 2.1, 1.25])
    # home minus current = (0, -0.1, +0.05) in Σ_I = (-0.1, 0, +0.05) in Σ_H,t0
    assert delta_p_h(home, p_h) == pytest.approx([-0.1, 0.0, 0.05])
    assert delta_p_b(home, p_h, None, np.array([0.0, -0.2, 0.2])) == pytest.approx(
        [-0.1, 0.0, 0.05]
    )


def test_v_b_is_rotated_into_home_frame():
    home = home_facing_y()
    assert v_b(home, np.array([0.0, 0.2, 0.0])) == pytest.approx([0.2, 0.0, 0.0])
    assert v_b(home, np.array([0.3, 0.0, -0.1])) == pytest.approx([0.0, -0.3, -0.1])


def test_delta_p_e_zero_when_compensated():
    home = home_facing_y()
    p_h = np.array([1.0, 2.1, 1.25])  # 0.1 forward, 0.05 down
    dp_b = delta_p_b(home, p_h, None, np.zeros(3))
    # arm did nothing: EE displaced with the body, correction = (-0.1, 0, +0.05)
    dp_e = delta_p_e(dp_b, delta_p_be(home, np.array([0.4, 0.0, -0.2]), np.eye(3)))
    assert dp_e == pytest.approx([-0.1, 0.0, 0.05])
    assert ee_displacement(dp_e) == pytest.approx([0.1, 0.0, -0.05])
    # arm pulled the EE back 0.1 and up 0.05 in Σ_B: the EE is where it was, no correction
    dp_be = delta_p_be(home, np.array([0.3, 0.0, -0.15]), np.eye(3))
    assert dp_be == pytest.approx([0.1, 0.0, -0.05])
    assert delta_p_e(dp_b, dp_be) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)


def test_delta_p_be_with_rotated_mount_and_torso():
    home = home_facing_y(p_e0=(0.1, 0.2, 0.3))
    r_hb = quat_to_matrix(quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), math.pi / 2))
    # R_B^H maps (x, y, z)_B -> (x, -z, y)_H
    got = delta_p_be(home, np.array([0.1, 0.2, 0.3]), r_hb)
    assert got == pytest.approx([0.0, 0.0, 0.0])
    got = delta_p_be(home, np.array([0.1, 0.25, 0.3]), r_hb)
    assert got == pytest.approx([0.0, 0.0, -0.05])
    # the torso turned 90° about its z since t0: current EE offset rotated once more
    r_hk = quat_to_matrix(quat_from_axis_angle(Z, math.pi / 2))
    got = delta_p_be(home, np.array([0.1, 0.2, 0.3]), r_hb, r_hk)
    assert got == pytest.approx(r_hb @ [0.1, 0.2, 0.3] - r_hk @ r_hb @ [0.1, 0.2, 0.3])


def test_delta_p_b_with_torso_rotation():
    q_h0 = np.array([1.0, 0.0, 0.0, 0.0])
    home = HomeFrame.capture(0.0, np.zeros(3), q_h0, np.zeros(3), np.eye(3))
    p_hb = np.array([0.0, -0.2, 0.0])
    r_h = quat_to_matrix(quat_from_axis_angle(Z, math.pi / 2))
    # base went from (0, -0.2, 0) to (0.2, 0, 0): home minus current
    assert delta_p_b(home, np.zeros(3), r_h, p_hb) == pytest.approx([-0.2, -0.2, 0.0])


def test_delta_q():
    home = home_facing_y()
    q_e = quat_from_axis_angle(Z, math.radians(10.0))
    dq = delta_q(home.q_e0_b, q_e)
    # desired ⊗ current⁻¹: a -10° turn about z brings the EE back
    assert dq == pytest.approx([math.cos(math.radians(5)), 0, 0, -math.sin(math.radians(5))])
    # non-identity desired orientation: error expressed in Σ_B
    q_d = quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), math.pi / 2)
    q_c = quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), math.pi / 2 + 0.2)
    assert delta_q(q_d, q_c) == pytest.approx([math.cos(0.1), -math.sin(0.1), 0, 0])
    # sign-normalised: the same rotation given as -q gives the same error
    assert delta_q(q_d, -q_c) == pytest.approx(delta_q(q_d, q_c))
    assert delta_q(q_d, q_d) == pytest.approx([1, 0, 0, 0])

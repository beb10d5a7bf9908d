"""Evaluation indices against hand-computed examples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sracomp.errors import TrajectoryError
from sracomp.evaluation.indices import (
    count_violations,
    orientation_error_deg,
    paper_indices,
    run_indices,
)
from sracomp.kinematics.arm import JointLimits
from sracomp.spatial import quat_from_axis_angle


def test_paper_indices_hand_computed():
    t = np.arange(7.0)  # t <= 3: samples 0..3 form the initial window; 4..6 the evaluation
    rho = np.array(
        [
            [1, 0, 5],
            [1, 0, 5],
            [1, 0, 5],
            [1, 0, 5],
            [2, 0, 5],
            [3, 0, 5],
            [4, 0, 11],
        ],
        dtype=float,
    )
    ind = paper_indices(t, rho)
    assert ind.rho_initial == pytest.approx((1, 0, 5))
    assert ind.rho_mean == pytest.approx((3, 0, 7))
    assert ind.s == pytest.approx((1.0, 0.0, math.sqrt(12.0)))
    assert ind.e == pytest.approx((2, 0, 2))
    assert ind.e_max == pytest.approx((1, 0, 4))
    assert ind.d_e == pytest.approx(math.sqrt(8.0 / 17.0))


def test_paper_indices_need_both_windows():
    with pytest.raises(TrajectoryError):
        paper_indices(np.arange(3.0), np.zeros((3, 3)))


def test_run_indices_hand_computed():
    t = np.array([0.0, 1.0, 4.0, 5.0])
    ee_p = np.array([[0, 0, 0], [0.5, 0, 0], [0.003, 0.004, 0], [0, 0, -0.01]], dtype=float)
    q_ref = np.array([1.0, 0, 0, 0])
    ee_q = np.array(
        [q_ref, q_ref, quat_from_axis_angle(np.array([0, 0, 1.0]), math.radians(3)), q_ref]
    )
    q = np.zeros((4, 2))
    qdot = np.array([[0, 0], [0.1, -0.2], [0.05, 0], [0, 0]], dtype=float)
    lim = JointLimits(np.array([-1.0, -1.0]), np.array([1.0, 1.0]), np.array([0.2, 0.4]))
    ind = run_indices(t, ee_p, ee_q, q, qdot, lim)
    # evaluation window t > 3: errors 5 mm and 10 mm
    assert ind.rms_pos == pytest.approx(math.sqrt((0.005**2 + 0.01**2) / 2))
    assert ind.max_pos == pytest.approx(0.01)
    assert ind.rms_rot_deg == pytest.approx(math.sqrt(9.0 / 2))
    assert ind.peak_joint_speed == pytest.approx(0.2)
    assert ind.peak_speed_ratio == pytest.approx(0.5)
    assert ind.position_violations == 0 and ind.velocity_violations == 0


def test_violation_counts():
    lim = JointLimits(np.array([-1.0]), np.array([1.0]), np.array([0.5]))
    q = np.array([[0.0], [1.0], [1.0 + 1e-12], [-1.5]])
    qdot = np.array([[0.5], [0.5000001], [0.0], [-0.6]])
    assert count_violations(q, qdot, lim) == (2, 2)


def test_orientation_error_sign_invariant():
    q = quat_from_axis_angle(np.array([1.0, 0, 0]), 0.3)
    assert orientation_error_deg(np.array([q, -q]), np.array([1.0, 0, 0, 0])) == pytest.approx(
        [math.degrees(0.3)] * 2
    )


def test_command_smoothness_of_a_known_command():
    """A command alternating ±0.1 rad/s every 0.1 s (logged 4× per period) on one joint and
    held at 0.05 on another: changes of 0.2 rad/s per 0.1 s, 10 reversals per second."""
    from sracomp.evaluation.indices import command_smoothness

    k = np.arange(80)
    t = 0.025 * k
    flip = np.where((k // 4) % 2 == 0, 0.1, -0.1)
    qdot = np.column_stack((flip, np.full_like(t, 0.05)))
    acc, rev = command_smoothness(t, qdot, t_init=-1.0)
    # changes of 0.2 rad/s every 0.1 s on joint 1, none on joint 2: RMS over both joints
    assert acc == pytest.approx(np.sqrt(0.5 * (0.2 / 0.1) ** 2), rel=1e-6)
    assert rev == pytest.approx(19 / (t[-1] - t[0]), rel=1e-6)


def test_errors_are_measured_from_where_the_ee_was_at_homing(setup):
    """The wearer moves 2 cm in the first 0.5 s, then stands still: the loop homes once a
    0.5 s window is still (the ramp stays within 10 mm of its mean), on that window's trend at
    its end, so the reference — the EE's true pose at homing, from the simulated torso, not the
    controller's state — is the EE 2 cm on from its first logged pose, and the arm holding the
    EE there scores ≈ 0 from it (the window's mean would have held it 1 cm short)."""
    from sracomp.evaluation.experiments import run_experiment
    from sracomp.motion.trajectory import TorsoTrajectory
    from sracomp.sim.conditions import get_conditions

    t = np.arange(0.0, 6.0, 0.001)
    x = np.clip(t / 0.5, 0.0, 1.0) * 0.02
    p = np.column_stack((x, 0 * t, 1.3 + 0 * t))
    traj = TorsoTrajectory(t, p, np.tile([1.0, 0, 0, 0], (t.size, 1)), name="homing_moves")
    rec = run_experiment(setup, "rjm", traj, get_conditions("ideal"))
    res = rec.result
    assert 0.5 - 1e-9 <= res.t_home < 1.1
    k = int(np.argmax(res.t >= res.t_home))
    assert res.home_ee_p == pytest.approx(res.ee_p[k], abs=1e-4)  # the plant's EE at homing
    assert res.home_ee_p[0] - res.ee_p[0, 0] == pytest.approx(0.02, abs=1e-4)
    assert rec.run.rms_pos < 0.0005  # it holds the EE where it was
    assert rec.result.meta["errors_from"].startswith("the reference")

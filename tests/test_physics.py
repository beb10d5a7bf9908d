"""Tests that pin the physics of the control step against independent maths: the truth is the
EE pose of torso ∘ mount ∘ FK(q), differentiated numerically here — never a second copy of the
controller's formulas.

Mutation check (docs/testing.md): flipping the sign of the lever arm ω × p, of ω_B, or the order
of the quaternion error ΔQ = Q_d ⊗ Q_c⁻¹ in the controller makes a test here fail.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.compensation.methods import get_method, method_config
from sracomp.evaluation.experiments import run_preset
from sracomp.motion.trajectory import TorsoSample
from sracomp.sim.conditions import CONDITIONS
from sracomp.spatial import matrix_to_quat, quat_from_rotvec, quat_multiply, quat_to_matrix

DT = 1.0 / 60.0


def ee_pose(setup, p_h, r_h, q):
    """The EE in Σ_I: torso pose ∘ mount ∘ FK(q) (positions m, rotation matrices)."""
    p_b, r_b = setup.arm.fk(q)
    return setup.mount.ee_in_world(p_h, r_h, p_b, r_b)


def torso_at(t, p0, q0, v, w):
    """A torso moving with constant linear velocity v and angular velocity w (Σ_I)."""
    q = quat_multiply(quat_from_rotvec(np.asarray(w) * t), q0)
    return p0 + np.asarray(v) * t, quat_to_matrix(q), q


def ee_twist(setup, p0, q0, v, w, t, q, qdot, h=1e-6):
    """EE linear velocity (Σ_I) and angular velocity (Σ_I) by central differences in time
    while the torso moves and the joints move with qdot."""
    pa, ra = ee_pose(setup, *torso_at(t + h, p0, q0, v, w)[:2], q + h * qdot)
    pb, rb = ee_pose(setup, *torso_at(t - h, p0, q0, v, w)[:2], q - h * qdot)
    lin = (pa - pb) / (2 * h)
    s = (ra - rb) / (2 * h) @ ee_pose(setup, *torso_at(t, p0, q0, v, w)[:2], q)[1].T
    return lin, np.array([s[2, 1], s[0, 2], s[1, 0]])


def one_step(setup, solver, v, w, *, k_p=0.0, k_o=0.0, pinv="mp", q=None):
    """Home on a still torso, then one step of ``solver`` with the torso moving at (v, w),
    zero latency, exact velocities in the sample, feedback gains as given."""
    cfg = ControllerConfig(
        solver=solver, rotation=True, estimator="sample", predict=False, k_p=k_p, k_o=k_o,
        pinv=pinv, max_torso_speed=50.0, acceleration_limits=False,
    )  # fmt: skip
    c = CompensationController(setup.arm, setup.mount, cfg)
    p0 = np.array([0.1, -0.2, 1.3])
    q0 = matrix_to_quat(quat_to_matrix(quat_from_rotvec(np.array([0.1, -0.2, 0.7]))))
    q = setup.q0 if q is None else q
    c.reset(TorsoSample(0.0, p0, q0, np.zeros(3), np.zeros(3)), setup.q0)
    p_t, _, q_t = torso_at(DT, p0, q0, v, w)
    qdot = np.array(c.step(TorsoSample(DT, p_t, q_t, np.array(v), np.array(w)), q))
    return c, qdot, (p0, q0, DT, q)


TWISTS = [
    ((0.05, -0.03, 0.02), (0.0, 0.0, 0.0)),  # translation only
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.4)),  # yaw: the lever arm ω × p must be cancelled
    ((0.02, 0.01, -0.03), (0.3, -0.2, 0.25)),  # both
]


@pytest.mark.parametrize(("v", "w"), TWISTS)
def test_rjm_step_cancels_position_and_kept_orientation(setup, v, w):
    _, qdot, (p0, q0, t, q) = one_step(setup, "rjm", v, w)
    lin, ang = ee_twist(setup, p0, q0, v, w, t, q, qdot)
    moving = np.linalg.norm(ee_twist(setup, p0, q0, v, w, t, q, 0 * qdot)[0])
    assert moving > 0.01  # the torso alone would move the EE
    assert np.linalg.norm(lin) < 1e-6 * max(1.0, moving)
    # RJM keeps ω_y and ω_z of Σ_B (releases ω_x): those cancel, whatever ω_x does
    _, r_h, _ = torso_at(t, p0, q0, v, w)
    ang_b = (r_h @ setup.mount.r_hb).T @ ang
    assert abs(ang_b[1]) < 1e-6 and abs(ang_b[2]) < 1e-6


@pytest.mark.parametrize(("v", "w"), TWISTS)
@pytest.mark.parametrize("solver", ["nbm", "hqp", "bounded"])
def test_position_twist_is_cancelled(setup, solver, v, w):
    _, qdot, (p0, q0, t, q) = one_step(setup, solver, v, w)
    lin, _ = ee_twist(setup, p0, q0, v, w, t, q, qdot)
    assert np.linalg.norm(lin) < 1e-5


def test_position_feedback_closes_the_error(setup):
    """A still torso and an EE displaced from home: one step with K_P moves the EE back along
    the error by K_P Δt of it (first order)."""
    k_p = 5.0
    q = setup.q0 + np.array([0.02, -0.015, 0.01, 0.0, 0.01, 0.0])
    _, qdot, (p0, q0, t, _) = one_step(setup, "rjm", (0, 0, 0), (0, 0, 0), k_p=k_p, q=q)
    home, _ = ee_pose(setup, *torso_at(0.0, p0, q0, (0, 0, 0), (0, 0, 0))[:2], setup.q0)
    now, _ = ee_pose(setup, *torso_at(t, p0, q0, (0, 0, 0), (0, 0, 0))[:2], q)
    lin, _ = ee_twist(setup, p0, q0, (0, 0, 0), (0, 0, 0), t, q, qdot)
    assert lin == pytest.approx(k_p * (home - now), rel=1e-3, abs=1e-6)


def test_orientation_feedback_turns_back(setup):
    """The EE turned away from its home orientation (still torso): with K_O the RJM step turns
    it back about the error axis (kept axes), at K_O times the error."""
    k_o = 2.0
    q = setup.q0 + np.array([0.0, 0.0, 0.0, 0.05, -0.04, 0.06])  # wrist: orientation error
    _, qdot, (p0, q0, t, _) = one_step(setup, "rjm", (0, 0, 0), (0, 0, 0), k_o=k_o, q=q)
    r_h = torso_at(t, p0, q0, (0, 0, 0), (0, 0, 0))[1]
    _, r_home = ee_pose(setup, p0, r_h, setup.q0)
    _, r_now = ee_pose(setup, p0, r_h, q)
    err = r_home @ r_now.T  # the rotation that brings the EE home, in Σ_I
    angle = math.acos(max(-1.0, min(1.0, (np.trace(err) - 1) / 2)))
    axis = np.array([err[2, 1] - err[1, 2], err[0, 2] - err[2, 0], err[1, 0] - err[0, 1]])
    eps = axis / (2 * math.sin(angle)) * math.sin(angle / 2)  # vector part of the error
    _, ang = ee_twist(setup, p0, q0, (0, 0, 0), (0, 0, 0), t, q, qdot)
    r_b = r_h @ setup.mount.r_hb
    want_b, got_b = r_b.T @ (k_o * eps), r_b.T @ ang
    assert got_b[1:] == pytest.approx(want_b[1:], rel=1e-3, abs=1e-6)  # the kept axes


@pytest.mark.parametrize(
    ("preset", "pos_mm", "rot_deg", "accel"),
    # ours keeps all three orientation axes (below the position): 0.3° on twist and random6d,
    # 2.3° on lean today, where the joints cannot also hold the EE's pitch; a wrong ω_B or
    # lever arm breaks these bounds.
    # With the acceleration limits (the default) random6d's orientation pays for them: the
    # position level takes the 5 rad/s² budget first (6° measured).
    [
        ("twist", 3.0, 3.0, False),
        ("lean", 3.0, 10.0, False),
        ("random6d", 3.0, 3.0, False),
        ("twist", 3.0, 3.0, True),
        ("lean", 3.0, 10.0, True),
        ("random6d", 3.0, 8.0, True),
    ],
)
def test_rotating_presets_are_compensated_in_position_and_orientation(
    setup, setup_no_accel, preset, pos_mm, rot_deg, accel
):
    """ours under datasheet conditions keeps the EE within absolute bounds on the presets
    that turn the torso (the ω × p lever arm and ω_B both matter there)."""
    rec = run_preset(setup if accel else setup_no_accel, "ours", preset, CONDITIONS["datasheet"])
    assert 1000 * rec.run.rms_pos < pos_mm
    assert rec.run.rms_rot_deg < rot_deg


def test_method_registry_gives_the_physics_tests_real_methods():
    cfg = method_config(ControllerConfig(), get_method("ours"), dt=DT)
    assert cfg.rotation and cfg.solver == "bounded"

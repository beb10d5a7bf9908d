"""MuJoCo physics: the generated model against the URDF and Pinocchio, the wearer, rendering."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from conftest import random_q
from sracomp.compensation.controller import CompensationController
from sracomp.evaluation.experiments import PhysicsOptions, run_experiment
from sracomp.kinematics.mount import Mount
from sracomp.motion.presets import make_trajectory
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.sim.conditions import get_conditions
from sracomp.spatial import quat_from_rotvec, quat_to_matrix

pytest.importorskip("mujoco")
from sracomp.sim.mujoco_sim import (
    SERVOS,
    MujocoWorld,
    VideoUnavailableError,
    check_offscreen_gl,
    import_mujoco,
)

mujoco = import_mujoco()  # headless EGL unless a display or MUJOCO_GL says otherwise


def world_for(
    arm, mount=None, home_p=(0.2, -0.1, 1.3), home_rv=(0.0, 0.0, 0.0), q0=None, servo=None
):
    mount = mount or Mount.preset("right")
    ctl = CompensationController(arm, mount)
    q0 = np.zeros(arm.n) if q0 is None else q0
    servo = servo or SERVOS["realistic"]
    home_q = quat_from_rotvec(np.array(home_rv))
    # the dynamics alone: the default posture's upper arm touches the head at rest (contacts
    # are tested on their own below)
    return ctl, MujocoWorld(ctl, np.array(home_p), home_q, q0, servo=servo, contacts=False)


@pytest.mark.parametrize("arm_name", ["gen3lite", "panda"])
def test_generated_model_matches_the_urdf(arm_name, request):
    arm = request.getfixturevalue(arm_name)
    _, w = world_for(arm)
    m = w.model
    for k, name in enumerate(arm.joint_names):
        j = m.joint(name)
        assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert np.allclose(j.axis, [0, 0, 1])  # every URDF axis is z
        assert np.allclose(j.range, [arm.limits.lower[k], arm.limits.upper[k]])
        body = m.body(f"{name}_link")
        inertia = arm.model.inertias[k + 1]
        assert body.mass[0] == pytest.approx(inertia.mass)
        assert np.allclose(body.ipos, inertia.lever)
        # MuJoCo diagonalises the inertia: compare eigenvalues
        assert np.allclose(
            np.sort(body.inertia), np.sort(np.linalg.eigvalsh(inertia.inertia)), atol=1e-12
        )
        assert m.actuator(f"{name}_motor").forcerange[1] == pytest.approx(arm.model.effortLimit[k])
    assert m.joint("torso_free").type[0] == mujoco.mjtJoint.mjJNT_FREE


@pytest.mark.parametrize("arm_name", ["gen3lite", "panda"])
def test_mujoco_kinematics_agree_with_pinocchio(arm_name, request, rng):
    """An independent check of the kinematics: MuJoCo's EE site and mj_jacSite vs Pinocchio."""
    arm = request.getfixturevalue(arm_name)
    mount = Mount.preset("left", offset=(0.02, -0.01, 0.03), rpy=(0.1, -0.2, 0.3))
    home_p, home_rv = np.array([0.4, -0.3, 1.25]), np.array([0.1, 0.2, 0.7])
    _, w = world_for(arm, mount, home_p, home_rv)
    r_h = quat_to_matrix(quat_from_rotvec(home_rv))
    r_b = r_h @ mount.r_hb
    jacp = np.zeros((3, w.model.nv))
    jacr = np.zeros((3, w.model.nv))
    for _ in range(15):
        q = random_q(arm, rng)
        w.data.qpos[w.qpos_adr] = q
        mujoco.mj_forward(w.model, w.data)
        p_e, r_e = arm.fk(q)
        p_world, r_world = mount.ee_in_world(home_p, r_h, p_e, r_e)
        site_p, site_q = w.ee()
        assert site_p == pytest.approx(p_world, abs=1e-9)
        assert np.allclose(quat_to_matrix(site_q), r_world, atol=1e-9)
        mujoco.mj_jacSite(w.model, w.data, jacp, jacr, w.site)
        jac_b = arm.jacobian(q)
        assert np.allclose(jacp[:, w.dof_adr], r_b @ jac_b[:3], atol=1e-9)
        assert np.allclose(jacr[:, w.dof_adr], r_b @ jac_b[3:], atol=1e-9)


@pytest.mark.parametrize("arm_name", ["gen3lite", "panda"])
def test_the_arm_feels_the_acceleration_of_the_torso(arm_name, request, rng):
    """The base's acceleration reaches the arm's dynamics. Independent maths: Pinocchio's
    fixed-base arm, whose root is given the spatial acceleration of the torso's (a, ω̇) at
    rest through its gravity field (RNEA starts from a₀ = −gravity); with gravity compensated
    and no drive torque, q̈ = −(M + armature)⁻¹ τ(q), τ the RNEA torque at q̇ = q̈ = 0. (A mocap
    torso leaves q̈ = 0; a flipped sign of the imposed linear acceleration, or the angular one
    imposed in Σ_I instead of the torso frame, fails.)"""
    import pinocchio as pin

    from sracomp.sim.mujoco_model import JointDynamics

    arm = request.getfixturevalue(arm_name)
    mount = Mount.preset("right")
    home_p, home_rv = np.array([0.2, -0.1, 1.3]), np.array([0.05, -0.1, 0.4])
    home_q = quat_from_rotvec(home_rv)
    ctl = CompensationController(arm, mount)
    dyn = JointDynamics(damping=0.0, armature=0.1)
    world = MujocoWorld(ctl, home_p, home_q, np.zeros(arm.n), joint_dynamics=dyn,
                        contacts=False)  # fmt: skip
    world.data.ctrl[:] = 0.0
    world.model.actuator_biasprm[world.actuators, :] = 0.0  # drive off; gravity compensated
    model = arm.model.copy()
    data = model.createData()
    r_world_root = quat_to_matrix(home_q) @ mount.r_hb @ arm.base_rotation_in_root().T
    for _ in range(4):
        q = random_q(arm, rng)
        acc = rng.normal(size=3) * 3.0  # m/s², world frame
        alpha = rng.normal(size=3) * 3.0  # rad/s², world frame
        world.data.qpos[world.qpos_adr] = q
        world.data.qvel[:] = 0.0
        world.set_torso(home_p, home_q, acc=acc, ang_acc=alpha)
        mujoco.mj_forward(world.model, world.data)
        root = world.data.xpos[world.model.body("arm_root").id] - home_p
        model.gravity = pin.Motion(
            -r_world_root.T @ (acc + np.cross(alpha, root)), -r_world_root.T @ alpha
        )
        mass = pin.crba(model, data, q) + np.eye(arm.n) * dyn.armature
        mass = np.triu(mass) + np.triu(mass, 1).T
        expected = -np.linalg.solve(mass, pin.computeGeneralizedGravity(model, data, q))
        got = world.data.qacc[world.dof_adr]
        assert np.abs(expected).max() > 0.1  # the push is there to be felt
        np.testing.assert_allclose(got, expected, rtol=1e-3, atol=1e-4)
        base = world.data.qacc[world.torso_dof : world.torso_dof + 3]
        np.testing.assert_allclose(base, acc, rtol=1e-3, atol=1e-4)
    # the torso's velocity lands in Σ_I as given (MuJoCo holds ω in the body frame)
    v, w = rng.normal(size=3), rng.normal(size=3)
    world.set_torso(home_p, home_q, v, w)
    mujoco.mj_forward(world.model, world.data)
    twist = np.zeros(6)  # (ω, v) in Σ_I at the torso origin
    mujoco.mj_objectVelocity(
        world.model, world.data, mujoco.mjtObj.mjOBJ_XBODY, world.model.body("torso").id, twist, 0
    )
    np.testing.assert_allclose(twist, np.r_[w, v], atol=1e-12)


def run(setup, method, traj, cond="ideal", servo="realistic", engine="mujoco"):
    return run_experiment(
        setup,
        method,
        traj,
        get_conditions(cond),
        engine=engine,
        physics=PhysicsOptions(servo=servo, contacts=False),  # the dynamics alone (see world_for)
    )


def still_trajectory(seconds=4.0):
    t = np.linspace(0.0, seconds, 401)
    return TorsoTrajectory(
        t,
        np.tile([0.1, 0.2, 1.3], (t.size, 1)),
        np.tile([0.9238795, 0, 0, 0.3826834], (t.size, 1)),
        name="still",
    )


def test_still_wearer_leaves_the_ee_still(setup):
    for method in ("none", "rjm"):
        rec = run(setup, method, still_trajectory())
        assert rec.run.max_pos < 1e-5  # the servo holds the arm against gravity


def test_moving_wearer_carries_the_ee_without_compensation(setup):
    rec = run(setup, "none", make_trajectory("ud"))
    res = rec.result
    ee = res.ee_p - res.ee_p[0]
    torso = res.torso_p - res.torso_p[0]
    assert np.max(np.linalg.norm(ee - torso, axis=1)) < 2e-4  # moves with the body
    assert rec.run.rms_pos > 0.03


@pytest.mark.parametrize("preset", ["lr", "fb"])
def test_rjm_compensates_in_physics(setup, preset):
    none = run(setup, "none", make_trajectory(preset), "datasheet")
    rjm = run(setup, "rjm", make_trajectory(preset), "datasheet")
    assert rjm.run.rms_pos < 0.1 * none.run.rms_pos
    assert rjm.run.position_violations == 0 and rjm.run.velocity_violations == 0
    # the commands respect the limit exactly; the simulated joints follow them within 10 %
    assert rjm.run.actual_peak_speed_ratio < 1.1


def test_stiff_servo_agrees_with_the_kinematic_simulator(setup):
    """No latency, no noise, stiff joints: both engines give the same EE trajectory."""
    traj = make_trajectory("random3d")
    kin = run(setup, "rjm", traj, engine="kinematic").result
    mj = run(setup, "rjm", traj, servo="stiff").result
    ref = np.array([np.interp(mj.t, kin.t, kin.ee_p[:, i]) for i in range(3)]).T
    diff = np.linalg.norm(mj.ee_p - ref, axis=1)
    assert np.sqrt(np.mean(diff**2)) < 3e-5 and diff.max() < 1e-4  # 0.03 mm RMS, 0.1 mm max


def test_offscreen_rendering_gives_real_frames(setup):
    mj = import_mujoco()
    _, w = world_for(setup.arm, q0=setup.q0)
    try:
        check_offscreen_gl()
        renderer = mj.Renderer(w.model, 120, 160)
    except VideoUnavailableError as exc:
        pytest.skip(str(exc))
    except Exception as exc:
        pytest.skip(f"no OpenGL backend can render here: {exc}")
    frames = []
    for cam in ("side", "front"):
        renderer.update_scene(w.data, camera=cam)
        frames.append(renderer.render())
    renderer.close()
    for img in frames:
        assert img.shape == (120, 160, 3)
        assert img.std() > 10.0  # not blank
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50


def test_cli_video_and_engine_column(tmp_path, capsys):
    from sracomp.cli.main import main

    t = np.arange(0.0, 4.0, 0.01)
    y = np.where(t > 2.0, 0.03 * np.sin(2 * (t - 2.0)), 0.0)
    rows = np.column_stack((t, 0 * t, y, 1.3 + 0 * t, 1 + 0 * t, 0 * t, 0 * t, 0 * t))
    csv = tmp_path / "torso.csv"
    np.savetxt(csv, rows, delimiter=",", header="t,px,py,pz,qw,qx,qy,qz", comments="")
    out = tmp_path / "run"
    code = main(
        [
            "simulate",
            "--trajectory",
            str(csv),
            "--engine",
            "mujoco",
            "--video",
            str(out / "run.gif"),
            "--out",
            str(out),
            "--no-figure",
        ]
    )
    err = capsys.readouterr().err
    assert code == 0, err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["meta"]["engine"] == "mujoco"
    if "no video" in err:
        pytest.skip("no OpenGL backend: " + err.split("no video:")[1].splitlines()[0])
    gif = (out / "run.gif").read_bytes()
    assert gif[:6] in (b"GIF89a", b"GIF87a") and len(gif) > 10_000
    code = main(
        [
            "compare",
            "--presets",
            "ud",
            "--methods",
            "none,rjm",
            "--conditions",
            "ideal",
            "--engine",
            "kinematic,mujoco",
            "--out",
            str(tmp_path / "c"),
            "--no-figure",
        ]
    )
    assert code == 0
    data = json.loads((tmp_path / "c" / "compare.json").read_text())
    assert {r["engine"] for r in data["rows"]} == {"kinematic", "mujoco"}


def test_drive_ramps_a_command_step_at_the_arm_acceleration_limit(gen3lite):
    """The drive's set-point limiter: a 1 rad/s step reaches the set-point after 1/a s in
    steps of a·Δt (the arm's own a, 5 rad/s² on the Gen3 lite); ``accel_limit = inf`` takes
    the step at once."""
    ctl, world = world_for(gen3lite)
    a = ctl.limits.acceleration
    cmd = np.full(gen3lite.n, 1.0)
    world.step(cmd)
    np.testing.assert_allclose(world.qdot_ref, a * world.dt)
    for _ in range(int(np.ceil(1.0 / (a.min() * world.dt))) + 1):
        world.step(cmd)
    np.testing.assert_allclose(world.qdot_ref, cmd)
    servo = dataclasses.replace(SERVOS["realistic"], accel_limit=math.inf)
    ctl, world = world_for(gen3lite, servo=servo)
    world.step(cmd)
    np.testing.assert_allclose(world.qdot_ref, cmd)


def test_stiff_drive_keeps_the_actual_speed_at_the_limit_under_saturation(setup):
    """Paper conditions (0.1 rad/s, saturated most of the time on fb): with acceleration-limited
    commands ramped by the drive, a stiff joint's actual speed stays within 6 % of its limit
    (measured 1.048; commands applied as steps overshoot to 1.2–2.5×)."""
    rec = run(setup, "ours", make_trajectory("fb"), "paper", servo="stiff")
    assert rec.run.velocity_violations == 0
    assert rec.run.actual_peak_speed_ratio < 1.06


def test_model_based_drive_keeps_the_actual_speed_within_5_percent_of_the_limit(setup):
    """The ``model`` drive (the realistic loops plus the set-point's inertia feed-forward)
    under paper conditions on fb: the actual joint speed stays within 5 % of the 0.1 rad/s
    limit (measured 1.018 on seeds 0–2; the decentralised ``realistic`` drive lets the joints'
    inertial coupling through, 1.10–1.13)."""
    rec = run(setup, "ours", make_trajectory("fb"), "paper", servo="model")
    assert rec.run.velocity_violations == 0
    assert rec.run.actual_peak_speed_ratio < 1.05


def test_realistic_servo_adds_little_error(setup):
    traj = make_trajectory("lr")
    kin = run(setup, "rjm", traj, "datasheet", engine="kinematic").run.rms_pos
    mj = run(setup, "rjm", traj, "datasheet").run.rms_pos
    assert mj < 1.5 * kin


def test_irregular_arrivals_drive_the_physics_too(setup):
    """Under the suit conditions (lost packets, jitter) MuJoCo holds each command until the next
    arrival as the kinematic plant does: the two agree within a millimetre and no limit is
    crossed."""
    traj = make_trajectory("ud")
    suit = get_conditions("suit")
    phys = run_experiment(setup, "ours", traj, suit, seed=1, engine="mujoco",
                          physics=PhysicsOptions(contacts=False))  # fmt: skip
    kin = run_experiment(setup, "ours", traj, suit, seed=1)
    assert len(phys.result.control_t) < 0.995 * (traj.duration * 60)  # samples were lost
    assert abs(phys.run.rms_pos - kin.run.rms_pos) < 0.001
    assert phys.run.position_violations == 0 and phys.run.velocity_violations == 0


def test_feedforward_drive_keeps_one_joints_ramp_from_pushing_the_others(gen3lite):
    """``Servo.feedforward``: the ramp's torque through M(q), so a ramp on the shoulder joint
    leaves the other joints' speeds an order of magnitude smaller than the decentralised drive
    does (their coupling through the off-diagonal inertia is fed forward)."""
    cmd = np.zeros(gen3lite.n)
    cmd[1] = 0.1
    others = np.arange(gen3lite.n) != 1
    pushed = {}
    for ff in (False, True):
        servo = dataclasses.replace(SERVOS["realistic"], feedforward=ff)
        _, world = world_for(gen3lite, q0=np.array([0.0, 0.6, 1.2, 0.3, 0.8, 0.2]), servo=servo)
        peak = 0.0
        for _ in range(40):
            world.step(cmd)
            peak = max(peak, float(np.abs(world.qdot[others]).max()))
        pushed[ff] = peak
        assert world.qdot[1] > 0.09  # the ramped joint itself moves as commanded
    assert pushed[False] > 1e-4
    assert pushed[True] < 0.1 * pushed[False]


def test_the_arm_touches_the_wearer_in_mujoco_where_its_posture_crosses_the_head(setup):
    """Contacts on (the default): at the default posture the upper arm overlaps the head at
    rest (−2 mm with 4 cm links): MuJoCo counts contact steps from the start, the head pushing
    the link; with --clearance's posture and keep_clear, none on the same motion."""
    from sracomp.app.setup import Setup
    from sracomp.io.posture_cache import working_posture

    traj = make_trajectory("ud")
    touched = run_experiment(setup, "ours", traj, get_conditions("datasheet"), engine="mujoco")
    contacts = touched.result.meta["contacts"]
    assert contacts["steps"] > 0 and contacts["first_at_s"] < 0.1
    assert "wearer_head" in contacts["first_pair"] and contacts["peak_normal_force_n"] > 1.0
    clear = working_posture(setup.arm, setup.mount, clearance=0.08)
    config = dataclasses.replace(setup.controller, keep_clear=True)
    kept = Setup.create(setup.arm, setup.mount, clear.q, config)
    free = run_experiment(kept, "ours", traj, get_conditions("datasheet"), engine="mujoco")
    assert free.result.meta["contacts"]["steps"] == 0
    off = run_experiment(setup, "ours", traj, get_conditions("datasheet"), engine="mujoco",
                         physics=PhysicsOptions(contacts=False))  # fmt: skip
    assert off.result.meta["contacts"] is None


def _measured_take(head_shift, seconds=2.0, yaw=0.4):
    """A still, yawed torso whose suit measures the standard body's segments (test_body's
    rest pose), the head (C1) moved ``head_shift`` (m, Σ_H)."""
    from test_body import _segments_at_rest

    t = np.linspace(0.0, seconds, int(60 * seconds) + 1)
    p, q = np.array([0.1, 0.2, 1.3]), quat_from_rotvec(np.array([0.0, 0.0, yaw]))
    local = _segments_at_rest()
    local[1] += head_shift
    seg = p + local @ quat_to_matrix(q).T
    traj = TorsoTrajectory(t, np.tile(p, (t.size, 1)), np.tile(q, (t.size, 1)), name="still")
    return traj.with_body(np.tile(seg, (t.size, 1, 1)))


def test_measured_parts_are_mocap_geoms_where_the_take_puts_them(setup):
    """MuJoCo's geometry of each measured part (its geom's centre ± half-length along its z
    axis) is the capsule of body.measured in Σ_I; the standard head, neck and arms are gone
    from the torso, the trunk and support stay."""
    from sracomp.body.measured import MEASURED_PARTS, measured_capsules
    from sracomp.sim.mujoco_sim import MujocoWorld, measured_body

    traj = _measured_take(np.array([0.0, 0.05, -0.02]))
    t_phys = np.arange(0.0, 0.5, 0.001)
    body = measured_body(traj, t_phys)
    c = CompensationController(setup.arm, setup.mount, setup.controller)
    world = MujocoWorld(c, traj.p[0], traj.q[0], setup.q0, body=body)
    world.set_body(100)
    mujoco.mj_forward(world.model, world.data)
    names = {world.model.geom(g).name for g in range(world.model.ngeom)}
    assert {"wearer_head", "wearer_neck", "wearer_right_forearm"}.isdisjoint(names)
    assert {"wearer_thorax", "wearer_shoulder_support"} <= names
    want = measured_capsules(traj.p[0], traj.q[0], traj.segments[0])
    rot = quat_to_matrix(traj.q[0])
    for (name, _, _), cap in zip(MEASURED_PARTS, want, strict=True):
        g = world.model.geom(f"wearer_{name.replace(' ', '_')}")
        centre = world.data.geom_xpos[g.id]
        axis = world.data.geom_xmat[g.id].reshape(3, 3)[:, 2]
        half = g.size[1] if g.type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE else 0.0
        a, b = traj.p[0] + rot @ cap[:3], traj.p[0] + rot @ cap[3:6]
        assert g.size[0] == pytest.approx(cap[6])
        ends = sorted([centre - half * axis, centre + half * axis], key=lambda e: e @ (b - a))
        assert np.allclose(ends, [a, b], atol=1e-8), name


def test_the_wearers_measured_head_is_what_the_arm_touches_in_mujoco(setup):
    """At the default posture the upper arm meets the standard head at rest at once (the test
    above). A measured head tilted 15 cm to the wearer's left leaves the arm untouched; one
    moved 5 cm towards the arm touches it, and the pair names the measured head."""
    ideal = get_conditions("ideal")
    away = run_experiment(setup, "none", _measured_take(np.array([0.0, 0.15, 0.0])), ideal,
                          engine="mujoco")  # fmt: skip
    assert away.result.meta["contacts"]["steps"] == 0
    into = run_experiment(setup, "none", _measured_take(np.array([0.0, -0.05, 0.0])), ideal,
                          engine="mujoco")  # fmt: skip
    contacts = into.result.meta["contacts"]
    assert contacts["steps"] > 0 and "wearer_measured_head" in contacts["first_pair"]

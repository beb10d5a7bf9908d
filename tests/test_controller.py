"""Controller: one object, safe on bad input, cancels base motion, config validation."""

from __future__ import annotations

import numpy as np
import pytest

from sracomp.compensation.controller import CompensationController, ControllerConfig, StepStatus
from sracomp.config import from_mapping
from sracomp.errors import ConfigError, TrajectoryError
from sracomp.io.configfile import load_toml
from sracomp.motion.trajectory import TorsoSample

ID = np.array([1.0, 0.0, 0.0, 0.0])


def sample(t, p, v=None):
    return TorsoSample(t, np.asarray(p, dtype=float), ID.copy(), v)


@pytest.fixture
def ctl(setup):
    c = CompensationController(setup.arm, setup.mount, ControllerConfig(solver="rjm"))
    c.reset(sample(0.0, [0, 0, 1.3]), setup.q0)
    return c


def test_not_homed_gives_zero(setup):
    c = CompensationController(setup.arm, setup.mount)
    out = c.step(sample(0.1, [0, 0, 1.3]), setup.q0)
    assert np.all(out == 0) and c.status == StepStatus.NOT_HOMED and c.status.halted


@pytest.mark.parametrize(
    "bad",
    [
        sample(1 / 60, [np.nan, 0, 1.3]),
        TorsoSample(1 / 60, np.array([0, 0, 1.3]), np.array([2.0, 0, 0, 0])),  # not unit
        TorsoSample(1 / 60, np.array([0, 0]), ID),
        sample(float("inf"), [0, 0, 1.3]),
        sample(0.0, [0.0, 0.0, 1.3]),  # time does not advance
    ],
)
def test_bad_samples_stop_the_arm(ctl, setup, bad):
    moving = ctl.step(sample(1 / 60, [0.001, 0, 1.3]), setup.q0)
    assert np.any(moving != 0)
    out = ctl.step(bad, setup.q0)
    assert np.all(out == 0)
    assert ctl.status & StepStatus.INVALID_INPUT


def test_bad_joint_vector_stops_the_arm(ctl, setup):
    q = setup.q0.copy()
    q[2] = np.nan
    assert np.all(ctl.step(sample(1 / 60, [0.001, 0, 1.3]), q) == 0)
    assert ctl.status & StepStatus.INVALID_INPUT
    assert np.all(ctl.step(sample(2 / 60, [0.001, 0, 1.3]), setup.q0[:3]) == 0)


def test_implausible_jump_is_rejected_not_followed(ctl, setup):
    out = ctl.step(sample(1 / 60, [0.5, 0, 1.3]), setup.q0)  # 30 m/s
    assert np.all(out == 0) and ctl.status & StepStatus.REJECTED_JUMP
    # the next plausible sample is used again
    out = ctl.step(sample(2 / 60, [0.001, 0, 1.3]), setup.q0)
    assert np.any(out != 0) and not ctl.status.halted


def test_reset_refuses_bad_data(setup):
    c = CompensationController(setup.arm, setup.mount)
    with pytest.raises(TrajectoryError):
        c.reset(sample(0.0, [np.nan, 0, 0]), setup.q0)
    with pytest.raises(TrajectoryError):
        c.reset(sample(0.0, [0, 0, 0]), setup.q0[:2])


@pytest.mark.parametrize("method", ["nbm", "rjm"])
def test_feedforward_cancels_base_velocity(setup, method):
    """With the true velocity and no error, J_Mv θ̇ = −v_B exactly (far from limits)."""
    c = CompensationController(
        setup.arm, setup.mount, ControllerConfig(solver=method, estimator="sample", pinv="mp")
    )
    v = np.array([0.02, -0.03, 0.01])
    c.reset(sample(0.0, [0, 0, 1.3], np.zeros(3)), setup.q0)
    out = c.step(sample(1 / 60, [0, 0, 1.3], v), setup.q0)
    jac = setup.arm.jacobian(setup.q0)
    assert jac[:3] @ out == pytest.approx(-v, abs=1e-12)


def test_still_torso_gives_zero_command(ctl, setup):
    for k in range(1, 10):
        out = ctl.step(sample(k / 60, [0, 0, 1.3]), setup.q0)
        assert np.allclose(out, 0.0, atol=1e-12)
        assert ctl.status == StepStatus.OK


def test_config_validation_and_loading(tmp_path):
    with pytest.raises(ConfigError, match="solver"):
        ControllerConfig(solver="pid")
    with pytest.raises(ConfigError, match="dt"):
        ControllerConfig(dt=0.0)
    cfg = from_mapping(ControllerConfig, {"solver": "nbm", "k_p": [1, 2, 3], "dt": 0.01})
    assert cfg.k_p == (1.0, 2.0, 3.0) and cfg.dt == 0.01
    with pytest.raises(ConfigError, match="unknown key kp"):
        from_mapping(ControllerConfig, {"kp": 1.0})
    with pytest.raises(ConfigError, match="expected a number"):
        from_mapping(ControllerConfig, {"sigma0": "small"})
    path = tmp_path / "c.toml"
    path.write_text('[controller]\nsolver = "rjm"\nrjm_release = "z"\n')
    assert load_toml(path, {"controller": ControllerConfig})["controller"].rjm_release == "z"
    path.write_text('[controller]\nmethod = "rjm"\n')  # the key of sracomp 0.1
    with pytest.raises(ConfigError, match=r"\[controller\] key method is now called solver"):
        load_toml(path, {"controller": ControllerConfig})
    path.write_text("[controler]\nmethod = 1\n")
    with pytest.raises(ConfigError, match="unknown table controler"):
        load_toml(path, {"controller": ControllerConfig})
    path.write_text("[controller\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_toml(path, {"controller": ControllerConfig})
    path.write_text("[controller]\n" + "# padding\n" * 110_000)  # 1.1 MB of comments
    with pytest.raises(ConfigError, match="larger than 1 MB"):
        load_toml(path, {"controller": ControllerConfig})
    with pytest.raises(ConfigError, match="larger than 1 MB"):  # without reading it all
        load_toml("/dev/zero", {"controller": ControllerConfig})
    path.write_bytes(b"[controller]\nk_p = 1.0 # \xff\n")
    with pytest.raises(ConfigError, match=r"cannot read config .*utf-8"):
        load_toml(path, {"controller": ControllerConfig})


def test_home_refinement_averages_while_still_and_stops_on_motion(setup):
    rng = np.random.default_rng(0)
    cfg = ControllerConfig(home_refine=True)
    c = CompensationController(setup.arm, setup.mount, cfg)
    true_p = np.array([0.0, 0.0, 1.3])
    c.reset(sample(0.0, true_p + rng.normal(0, 0.001, 3)), setup.q0)
    first = np.linalg.norm(c.home.p_h0 - true_p)
    for k in range(1, 200):
        c.step(sample(k / 60, true_p + rng.normal(0, 0.001, 3)), setup.q0)
    assert np.linalg.norm(c.home.p_h0 - true_p) < min(first, 0.0004)  # ~1 mm / sqrt(200)
    refined = c.home.p_h0.copy()
    homes = []
    for k in range(200, 320):  # the user walks off at 2 cm/s: refinement ends for good
        c.step(sample(k / 60, true_p + np.array([0.02 * (k - 199) / 60, 0, 0])), setup.q0)
        homes.append(c.home.p_h0.copy())
    assert np.array_equal(homes[-1], homes[len(homes) // 2])  # frozen once 4 mm away
    assert np.linalg.norm(homes[-1] - refined) < 0.0002  # the first mm of motion barely count
    plain = CompensationController(setup.arm, setup.mount, ControllerConfig())
    plain.reset(sample(0.0, true_p), setup.q0)
    plain.step(sample(1 / 60, true_p + 0.001), setup.q0)
    assert np.array_equal(plain.home.p_h0, true_p)  # off by default (the paper's home frame)


@pytest.mark.parametrize("method", ["rjm", "hqp"])
def test_warm_up_leaves_no_trace(setup, method):
    """warm_up loads the kernels and forgets: no home frame, and a later run is the same as
    on a controller that was never warmed up."""
    from sracomp.motion.presets import make_trajectory

    cfg = ControllerConfig(solver=method, estimator="imm")
    warm = CompensationController(setup.arm, setup.mount, cfg)
    cold = CompensationController(setup.arm, setup.mount, cfg)
    warm.warm_up(setup.q0 + 0.1)
    assert warm.home is None
    assert not np.any(warm.step(TorsoSample(0.1, np.zeros(3), ID), setup.q0))
    assert warm.status == StepStatus.NOT_HOMED
    traj = make_trajectory("sway")
    samples = [traj.sample(3.0 + k / 60) for k in range(60)]
    for c in (warm, cold):
        c.reset(samples[0], setup.q0)
    for s in samples[1:]:
        assert np.array_equal(warm.step(s, setup.q0), cold.step(s, setup.q0))


@pytest.mark.parametrize("method", ["rjm", "ours", "hqp"])
def test_acceleration_limits_hold_in_the_command(setup, method):
    """With acceleration_limits on, no command changes by more than a·Δt from the one before
    (the arm's own limits: 5 rad/s² for the Gen3 lite), while the position and speed limits
    still hold, on noisy paper-condition sensing (the worst case for jumpy commands)."""
    import dataclasses

    from sracomp.compensation.methods import get_method, method_config
    from sracomp.evaluation.experiments import run_experiment
    from sracomp.motion.presets import make_trajectory
    from sracomp.sim.conditions import get_conditions

    base = ControllerConfig(acceleration_limits=True)
    limited = dataclasses.replace(setup, controller=base, pinned=frozenset({"acceleration_limits"}))
    assert method_config(base, get_method(method), dt=1 / 60).acceleration_limits
    rec = run_experiment(limited, method, make_trajectory("random3d"), get_conditions("paper"))
    cmd = rec.result.qdot[::4]  # one row per control period
    accel = np.abs(np.diff(cmd, axis=0)) * 60.0
    assert np.max(accel) <= 5.0 * (1 + 1e-9)
    assert rec.run.position_violations == 0 and rec.run.velocity_violations == 0
    off = ControllerConfig(acceleration_limits=False)
    unlimited = dataclasses.replace(
        setup, controller=off, pinned=frozenset({"acceleration_limits"})
    )
    free = run_experiment(unlimited, method, make_trajectory("random3d"), get_conditions("paper"))
    assert np.max(np.abs(np.diff(free.result.qdot[::4], axis=0))) * 60.0 > 5.0  # it mattered


def test_refused_input_brakes_at_the_acceleration_limit(setup):
    """With acceleration limits, a refused sample gets a controlled stop: each joint's command
    shrinks by exactly a·Δt per step (closed form) until zero, never reversing; without them,
    an immediate zero."""
    dt, a = 1 / 60, 2.0
    for accel in (True, False):
        cfg = ControllerConfig(solver="bounded", dt=dt, acceleration_limits=accel,
                               max_acceleration=a)  # fmt: skip
        c = CompensationController(setup.arm, setup.mount, cfg)
        c.reset(sample(0.0, [0, 0, 1.3]), setup.q0)
        q = setup.q0.copy()
        for k in range(1, 90):  # the torso moves at 0.3 m/s: the arm compensates
            cmd = c.step(sample(k * dt, [0.3 * k * dt, 0, 1.3]), q).copy()
            q = q + cmd * dt
        assert np.max(np.abs(cmd)) > 0.1
        prev = cmd
        for k in range(90, 150):
            out = c.step(sample(k * dt, [np.nan, 0, 1.3]), q).copy()
            assert c.status & StepStatus.INVALID_INPUT
            want = np.sign(prev) * np.maximum(np.abs(prev) - a * dt, 0.0) if accel else 0 * prev
            assert out == pytest.approx(want, abs=1e-12)
            prev = out
            q = q + out * dt
        assert np.all(prev == 0.0)


def test_joint_reading_far_outside_its_limits_is_refused(ctl, setup):
    q = setup.q0.copy()
    q[1] = ctl.limits.upper[1] + 0.5
    assert np.all(ctl.step(sample(1 / 60, [0.001, 0, 1.3]), q) == 0)
    assert ctl.status & StepStatus.INVALID_INPUT
    q[1] = ctl.limits.upper[1] + 0.01  # an overshoot: the step runs (and brings it back)
    ctl.step(sample(2 / 60, [0.002, 0, 1.3]), q)
    assert not ctl.status.halted


def test_a_status_prints_its_names():
    """``print(ctl.status)`` shows the flags (Python 3.11's IntFlag would print the number)."""
    from sracomp.compensation.controller import StepStatus

    assert str(StepStatus(0)) == "OK"
    both = StepStatus.NEAR_SINGULARITY | StepStatus.VELOCITY_LIMITED
    assert set(str(both).split("|")) == {"NEAR_SINGULARITY", "VELOCITY_LIMITED"}
    assert int(both) == int(StepStatus.NEAR_SINGULARITY) + int(StepStatus.VELOCITY_LIMITED)

"""Beyond the paper: prediction, rotation compensation, strict HQP, axis selection, Pink, tables."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from conftest import random_q
from sracomp.compensation import state
from sracomp.compensation.estimation import Estimator, KalmanTuning, TorsoState
from sracomp.compensation.hqp import HQP
from sracomp.compensation.solvers import choose_release
from sracomp.evaluation.compare import rows_to_markdown, rows_to_matrix, run_grid
from sracomp.evaluation.experiments import run_preset
from sracomp.motion.presets import make_trajectory
from sracomp.motion.sensor import SensorModel
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.sim.conditions import get_conditions
from sracomp.spatial import quat_from_rotvec, quat_to_matrix
from sracomp.spatial.kernels import left_jacobian_apply

HORIZON = 0.030 + 1 / 120  # latency + half the hold: where the command takes effect on average


def prediction_errors(estimator, traj, samples, horizon):
    estimator.reset(samples[30])
    state = TorsoState()
    err = []
    for s in samples[31:]:
        estimator.update(s)
        estimator.predict(horizon, state)
        truth = traj.interpolate(np.array([s.t + horizon]))[0][0]
        if s.t > 3.0:
            err.append(np.linalg.norm(state.p - truth))
    return math.sqrt(float(np.mean(np.square(err))))


@pytest.mark.parametrize("preset", ["lr", "random3d"])
def test_kalman_prediction_beats_finite_differences(preset):
    traj = make_trajectory(preset)
    sensor = SensorModel(latency=0.03, noise_pos=0.001, seed=4)
    samples = sensor.measure(traj, sensor.arrival_times(traj.duration))
    fd = prediction_errors(Estimator("fd"), traj, samples, HORIZON)
    fd_no_pred = prediction_errors(Estimator("fd"), traj, samples, 0.0)
    kalman = Estimator("kalman", KalmanTuning(process_pos=0.03))
    kf = prediction_errors(kalman, traj, samples, HORIZON)
    imm = prediction_errors(Estimator("imm"), traj, samples, HORIZON)
    assert kf < 0.5 * fd and imm < 0.5 * fd
    assert kf < fd_no_pred  # predicting past the delay beats using the delayed sample
    assert kf < 0.0015 and imm < 0.0015


def test_kalman_handles_irregular_timestamps_and_drops():
    traj = make_trajectory("fb")
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.008, 0.03, size=2000))  # jittery 33–125 Hz
    t = t[(t < traj.duration) & (rng.random(t.size) > 0.2)]  # and 20 % dropped
    p, q, _, _ = traj.interpolate(t)
    samples = [
        TorsoSample(float(ti), pi + rng.normal(0, 0.001, 3), qi)
        for ti, pi, qi in zip(t, p, q, strict=True)
    ]
    kf = Estimator("kalman", KalmanTuning(process_pos=0.03))
    fd = Estimator("fd")
    assert prediction_errors(kf, traj, samples, HORIZON) < 0.5 * prediction_errors(
        fd, traj, samples, HORIZON
    )
    assert not kf.update(samples[-1])  # a repeated time stamp is refused


def test_orientation_filter_tracks_rotation_rate():
    traj = make_trajectory("twist")
    sensor = SensorModel(latency=0.0, noise_pos=0.0, noise_rot=0.0)
    samples = sensor.measure(traj, sensor.arrival_times(traj.duration))
    kf = Estimator("kalman")
    kf.reset(samples[0])
    state = TorsoState()
    for s in samples[1:900]:
        kf.update(s)
    kf.predict(0.0, state)
    truth = traj.interpolate(np.array([samples[899].t]))[3][0]
    assert state.w == pytest.approx(truth, abs=2e-3)


def test_left_jacobian_relates_rotation_vector_rate_to_angular_velocity():
    phi = np.array([0.3, -0.5, 0.2])
    phidot = np.array([0.1, 0.4, -0.3])
    h = 1e-6
    r0 = quat_to_matrix(quat_from_rotvec(phi - h * phidot))
    r1 = quat_to_matrix(quat_from_rotvec(phi + h * phidot))
    w_hat = (r1 - r0) / (2 * h) @ quat_to_matrix(quat_from_rotvec(phi)).T
    out = np.zeros(3)
    left_jacobian_apply(phi, phidot, out)
    assert out == pytest.approx([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]], abs=1e-7)


def hqp_task(seed: int, n: int, width: float):
    rng = np.random.default_rng(seed)
    task = state.task(n)[0]
    task.jac[:] = rng.normal(size=(6, n)) * 0.4
    task.v_b[:] = rng.normal(size=3) * 0.1
    task.w_b[:] = rng.normal(size=3) * 0.1
    task.dp_e[:] = rng.normal(size=3) * 0.01
    task.d_eps[:] = rng.normal(size=3) * 0.01
    task.q[:] = rng.normal(size=n)
    task.q_ref[:] = rng.normal(size=n)
    task.lower[:] = -rng.uniform(0.0, width, n)
    task.upper[:] = rng.uniform(0.0, width, n)
    return task


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.sampled_from([6, 7]), width=st.floats(0.0, 2.0))
@example(seed=11549, n=7, width=5.960464477539063e-08)  # a nearly collapsed box (found by search)
def test_hqp_respects_every_bound(seed, n, width):
    task = hqp_task(seed, n, width)
    solver = HQP()
    x = solver.solve(task)
    assert x.shape == (n,) and np.all(np.isfinite(x))
    assert np.all(x >= task.lower - 1e-7) and np.all(x <= task.upper + 1e-7)


@pytest.mark.parametrize("n", [6, 7])
def test_hqp_level1_equals_unconstrained_optimum_when_no_bound_is_active(n):
    for seed in range(20):
        task = hqp_task(seed, n, 1e3)
        x = HQP().solve(task)
        b_v = -task.v_b + 5.0 * task.dp_e
        jv = task.jac[:3]
        optimum = np.linalg.lstsq(jv, b_v, rcond=None)[0]
        assert jv @ x == pytest.approx(jv @ optimum, abs=1e-5)  # residual zero, as unconstrained
        b_w = 2.0 * task.d_eps - task.w_b
        if n == 6:  # 6 rows, 6 joints: the orientation is met exactly too
            assert task.jac[3:] @ x == pytest.approx(b_w, abs=1e-5)


def test_hqp_keeps_level1_when_bounds_bite():
    task = hqp_task(3, 6, 0.3)
    solver = HQP()
    x = solver.solve(task)
    # solve level 1 alone: its optimum J_v x must be kept by the full hierarchy
    eye = solver.regularization * np.eye(6)
    jv = task.jac[:3]
    b_v = -task.v_b + 5.0 * task.dp_e
    x1 = solver._solve(
        0, jv.T @ jv + eye, -jv.T @ b_v, np.zeros((0, 6)), np.zeros(0), task.lower, task.upper
    )
    assert solver.levels_solved >= 2
    assert jv @ x == pytest.approx(jv @ x1, abs=1e-6)


def test_rjm_auto_picks_the_best_conditioned_axis(gen3lite, rng):
    work = state.work(gen3lite.n)[0]
    for _ in range(10):
        jac = gen3lite.jacobian(random_q(gen3lite, rng))
        rows = np.array([0, 1, 2, 4, 5])
        chosen = "xyz"[choose_release(jac, rows, False, 1.2, work)]
        sig = {
            a: np.linalg.svd(
                jac[[0, 1, 2] + [3 + k for k in range(3) if "xyz"[k] != a]], compute_uv=False
            )[-1]
            for a in "xyz"
        }
        assert sig[chosen] == pytest.approx(max(sig.values()))
        assert tuple(rows) == (0, 1, 2, *(3 + k for k in range(3) if "xyz"[k] != chosen))


@pytest.mark.parametrize("preset", ["lean", "twist"])
def test_rotation_compensation_beats_the_paper_methods(setup, preset):
    cond = get_conditions("datasheet")
    rjm = run_preset(setup, "rjm", preset, cond).run
    ours = run_preset(setup, "ours", preset, cond).run
    hqp = run_preset(setup, "hqp", preset, cond).run
    assert ours.rms_pos < 0.2 * rjm.rms_pos and hqp.rms_pos < 0.2 * rjm.rms_pos
    assert ours.position_violations == hqp.position_violations == 0
    assert ours.velocity_violations == hqp.velocity_violations == 0


def test_pink_peer_runs_within_limits(setup):
    pytest.importorskip("pink")
    rec = run_preset(setup, "pink", "lr", get_conditions("paper"))
    none = run_preset(setup, "none", "lr", get_conditions("paper"))
    assert rec.run.rms_pos < 0.2 * none.run.rms_pos
    assert np.max(np.abs(rec.result.qdot)) <= 0.1
    assert rec.run.position_violations == 0 and rec.run.velocity_violations == 0


def test_table_numbers_come_from_the_ground_truth(setup):
    """A known motion: with 'none' the EE moves exactly with the torso, so its RMS is known."""
    t = np.arange(0.0, 8.0, 0.001)
    x = np.where(t > 3.0, 0.05 * np.sin(2 * math.pi * 0.25 * (t - 3.0)), 0.0)
    p = np.column_stack((x, 0 * t, 1.3 + 0 * t))
    traj = TorsoTrajectory(t, p, np.tile([1.0, 0, 0, 0], (t.size, 1)), name="known")
    # ideal sensing: the homing target (what errors are measured from) is then exactly the EE
    # pose at t = 0, and the EE of 'none' is the torso displacement from it
    rows, records = run_grid(
        setup, {"known": (traj, 0)}, ["none", "rjm", "oracle"], [get_conditions("ideal")]
    )
    none = rows[0]
    truth = records[0].result
    # the EE of 'none' is the torso displacement; the table must show exactly its RMS
    disp = np.abs(truth.torso_p[:, 0] - truth.torso_p[0, 0])[truth.t > 3.0]
    assert none.rms_pos == pytest.approx(math.sqrt(np.mean(disp**2)), rel=1e-9)
    assert none.rms_pos == pytest.approx(0.05 / math.sqrt(2), rel=0.02)  # RMS of a sine
    assert none.max_pos == pytest.approx(0.05, rel=1e-3)
    assert none.attenuation == pytest.approx(1.0)
    oracle = rows[2]
    assert oracle.oracle_ratio == pytest.approx(1.0)
    assert rows[1].oracle_ratio == pytest.approx(rows[1].rms_pos / oracle.rms_pos)
    md = rows_to_markdown(rows)
    assert f"| {1000 * none.rms_pos:.2f} |" in md.splitlines()[2]
    assert f"| known | {1000 * none.rms_pos:.2f} |" in rows_to_matrix(rows, "ideal")
    assert np.allclose(truth.home_ee_p, truth.ee_p[0], atol=1e-12)

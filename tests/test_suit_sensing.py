"""The suit's error model, irregular arrivals, velocity fusion, online noise estimation and the
RTS noisy-input floor — each against independent maths (closed forms, the truth, statistics
of known noise)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sracomp.compensation.estimation import (
    ADAPT_WARMUP,
    KalmanTuning,
    TorsoState,
    make_estimator,
)
from sracomp.compensation.methods import get_method
from sracomp.evaluation.experiments import run_experiment, run_preset
from sracomp.evaluation.smoothing import SmoothedSensor, rts_smooth
from sracomp.motion.presets import make_trajectory
from sracomp.motion.sensor import SensorModel
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.sim.conditions import Conditions, get_conditions
from sracomp.spatial.kernels import left_jacobian_apply, left_jacobian_inverse_apply


def test_velocity_channel_is_the_lagged_truth_plus_its_noise():
    traj = make_trajectory("fb")
    exact = SensorModel(noise_pos=0, noise_rot=0, velocity=True, velocity_lag=0.01)
    samples = exact.measure(traj, exact.arrival_times(traj.duration))
    k = 500
    _, _, v, w = traj.interpolate(np.array([samples[k].t - 0.01]))
    assert samples[k].v == pytest.approx(v[0]) and samples[k].w == pytest.approx(w[0])
    noisy = SensorModel(velocity=True, noise_vel=0.01, noise_angvel=0.002, velocity_lag=0.01)
    ns = noisy.measure(traj, noisy.arrival_times(traj.duration))
    dv = np.array([a.v - b.v for a, b in zip(ns, samples, strict=True)])
    dw = np.array([a.w - b.w for a, b in zip(ns, samples, strict=True)])
    assert np.std(dv) == pytest.approx(0.01, rel=0.05)
    assert np.std(dw) == pytest.approx(0.002, rel=0.05)
    # the white pose noise of a seed does not change when the extras are turned on
    plain = SensorModel().measure(traj, noisy.arrival_times(traj.duration))
    assert all(np.array_equal(a.p, b.p) for a, b in zip(plain, ns, strict=True))


def test_drift_and_jumps_have_their_stated_statistics():
    traj = make_trajectory("ud")
    base = SensorModel(noise_pos=0, noise_rot=0)
    arr = base.arrival_times(traj.duration)
    clean = np.array([s.p for s in base.measure(traj, arr)])
    steps = []
    for seed in range(20):
        drifted = SensorModel(noise_pos=0, noise_rot=0, drift=0.001, seed=seed)
        err = np.array([s.p for s in drifted.measure(traj, arr)]) - clean
        steps.append(np.diff(err, axis=0))
    # a random walk of 1 mm/√s: increments of 1 mm · √(1/60 s) per axis
    assert np.std(np.concatenate(steps)) == pytest.approx(0.001 * math.sqrt(1 / 60), rel=0.03)
    counts, sizes = [], []
    for seed in range(200):
        jumpy = SensorModel(noise_pos=0, noise_rot=0, jump_rate=0.2, jump_size=0.003, seed=seed)
        err = np.array([s.p for s in jumpy.measure(traj, arr)]) - clean
        d = np.linalg.norm(np.diff(err, axis=0), axis=1)
        counts.append(int(np.sum(d > 1e-9)))
        sizes += list(d[d > 1e-9])
        assert np.allclose(err[0], 0.0)
    # Poisson with mean rate × span; each jump 3 mm and it stays (the offset persists)
    assert np.mean(counts) == pytest.approx(0.2 * (arr[-1] - arr[0]), rel=0.1)
    assert np.mean(np.isclose(sizes, 0.003)) > 0.97  # (two in one period add up)


def test_loss_and_jitter_thin_and_delay_the_arrivals():
    traj = make_trajectory("lr")
    sensor = SensorModel(loss=0.1, jitter=0.004, seed=3)
    samples, arrivals = sensor.observe(traj)
    nominal = sensor.arrival_times(traj.duration)
    assert len(samples) == len(arrivals)
    assert 1.0 - len(arrivals) / len(nominal) == pytest.approx(0.1, abs=0.02)
    assert np.all(np.diff(arrivals) > 0.0)  # strictly: read one after the other
    # each sample's delay past its nominal instant k / rate = its time stamp + latency
    delay = arrivals - (np.array([s.t for s in samples]) - traj.t[0] + sensor.latency)
    assert np.all(delay >= -1e-12)
    assert np.mean(delay) == pytest.approx(0.004, rel=0.15)


def test_plant_holds_each_command_until_the_next_arrival_and_the_watchdog_stops_it(
    setup_no_accel,
):
    setup = setup_no_accel  # the watchdog's stop is then an immediate zero
    traj = make_trajectory("fb")
    lossy = Conditions("lossy", 0.0, 60.0, 0.03, 0.001, 0.2, loss=0.5)
    res = run_experiment(setup, "rjm", traj, lossy, seed=1).result
    # the log integrates the command in force: q(t + δ) − q(t) = q̇ δ on every row
    dq = np.diff(res.q, axis=0)
    dt = np.diff(res.t)[:, None]
    assert np.allclose(dq, res.qdot[:-1] * dt, atol=1e-12)
    # the command changes only at arrivals (and where the watchdog stops it)
    arrivals = res.control_t
    changed = np.flatnonzero(np.any(np.diff(res.qdot, axis=0) != 0.0, axis=1)) + 1
    gaps = np.diff(arrivals)
    long = np.flatnonzero(gaps > 0.1 + 1e-9)
    assert len(long) > 0  # 50 % loss: gaps of 7+ periods happen
    stops = arrivals[long] + 0.1
    for row in changed:
        t_row = res.t[row]
        at_arrival = np.min(np.abs(arrivals - t_row)) < 1e-9 or np.any(
            (arrivals[:-1] < t_row) & (t_row < arrivals[1:]) & (arrivals[1:] - t_row < 1 / 240)
        )
        assert at_arrival or np.min(np.abs(stops - t_row)) < 1 / 120
    for k in long:  # beyond the timeout the command is zero until the next sample
        rows = (res.t >= arrivals[k] + 0.1 + 1 / 240) & (res.t < arrivals[k + 1])
        assert np.all(res.qdot[rows] == 0.0)


def test_left_jacobian_inverse_inverts_the_left_jacobian():
    rng = np.random.default_rng(0)
    for _ in range(20):
        phi = rng.normal(size=3) * rng.uniform(0.0, 2.5)
        jl = np.zeros((3, 3))
        for i in range(3):
            left_jacobian_apply(phi, np.eye(3)[i], jl[:, i])
        x = rng.normal(size=3)
        out = np.zeros(3)
        left_jacobian_inverse_apply(phi, x, out)
        assert out == pytest.approx(np.linalg.solve(jl, x), abs=1e-10)


def _run_estimator(name, tuning, traj, sensor):
    est = make_estimator(name, tuning)
    samples = sensor.measure(traj, sensor.arrival_times(traj.duration))
    est.reset(samples[0])
    out, errs = TorsoState(), []
    for s in samples[1:]:
        est.update(s)
        est.predict(0.0, out)
        _, _, v, _ = traj.interpolate(np.array([s.t]))
        errs.append(out.v - v[0])
    return est, np.array(errs)


@pytest.mark.parametrize("name", ["kalman", "imm"])
def test_fusing_the_velocity_channel_sharpens_the_velocity_estimate(name):
    traj = make_trajectory("fb")
    sensor = SensorModel(velocity=True, noise_vel=0.01, noise_angvel=0.002)
    _, plain = _run_estimator(name, KalmanTuning(), traj, sensor)
    _, fused = _run_estimator(name, KalmanTuning(fuse_velocity=True), traj, sensor)
    after = slice(180, None)  # once moving
    rms_plain = np.sqrt(np.mean(plain[after] ** 2))
    rms_fused = np.sqrt(np.mean(fused[after] ** 2))
    # the channel's noise is 0.01 m/s; fused, the estimate is well below it, and clearly
    # better than from the 1 mm positions alone (measured: 1.6–1.7× better)
    assert rms_fused < 0.005 and rms_fused < 0.7 * rms_plain


def test_suit_estimator_takes_the_channel_or_falls_back_to_differences():
    est = make_estimator("suit")
    q = np.array([1.0, 0, 0, 0])
    est.reset(TorsoSample(0.0, np.zeros(3), q))
    out = TorsoState()
    est.update(TorsoSample(0.1, np.array([0.01, 0, 0]), q, np.array([0.5, 0, 0])))
    est.predict(0.0, out)
    assert out.v == pytest.approx([0.5, 0, 0])  # the suit's channel, not 0.1 m/s
    est.update(TorsoSample(0.2, np.array([0.03, 0, 0]), q))
    est.predict(0.0, out)
    assert out.v == pytest.approx([0.2, 0, 0])  # no channel: (0.03 − 0.01) / 0.1


@pytest.mark.parametrize("sigma", [0.0005, 0.001, 0.003])
def test_online_noise_estimate_finds_the_sensor_noise(sigma):
    traj = make_trajectory("random3d")
    sensor = SensorModel(noise_pos=sigma, noise_rot=math.radians(0.3))
    est, _ = _run_estimator("imm", KalmanTuning(adaptive=True), traj, sensor)
    assert math.sqrt(est.state[0].var_pos) == pytest.approx(sigma, rel=0.15)
    assert math.sqrt(est.state[0].var_rot) == pytest.approx(math.radians(0.3), rel=0.15)
    clean = SensorModel(noise_pos=0.0, noise_rot=0.0)
    est, _ = _run_estimator("imm", KalmanTuning(adaptive=True), traj, clean)
    assert math.sqrt(est.state[0].var_pos) < 1e-4  # the motion's own third differences


def test_rts_smoother_beats_the_filter_and_recovers_a_clean_line():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 10.0, 1 / 60)
    truth = np.column_stack((0.05 * t, 0.02 * np.sin(t), 0 * t))
    z = truth + rng.normal(0.0, 0.001, truth.shape)
    smooth, rate = rts_smooth(t, z, 0.1, 0.001)
    err = np.sqrt(np.mean((smooth[60:-60] - truth[60:-60]) ** 2))
    assert err < 0.45 * 0.001  # well below the raw 1 mm
    clean, rate = rts_smooth(t, truth, 0.1, 1e-6)
    assert np.allclose(clean, truth, atol=1e-6)
    assert np.allclose(rate[120:, 0], 0.05, atol=1e-3)


def test_noisy_floor_sees_the_same_samples_without_latency():
    traj = make_trajectory("ud")
    cond = get_conditions("datasheet")
    smoothed = SmoothedSensor(cond.sensor(seed=2))
    samples, arrivals = smoothed.observe(traj)
    assert np.allclose(np.diff(arrivals), 1 / 60)
    # the time stamp is the arrival instant itself: no latency
    assert samples[100].t == pytest.approx(traj.t[0] + arrivals[100])
    p_true = traj.interpolate(np.array([s.t for s in samples]))[0]
    raw = cond.sensor(seed=2).measure(traj, arrivals)
    p_raw_true = traj.interpolate(np.array([s.t for s in raw]))[0]
    err_s = np.sqrt(np.mean((np.array([s.p for s in samples]) - p_true) ** 2))
    err_r = np.sqrt(np.mean((np.array([s.p for s in raw]) - p_raw_true) ** 2))
    assert err_s < 0.5 * err_r


CLEAN = Conditions("clean", 0.0, 60.0, 0.03, 0.0, 0.0, suit_velocity=False)  # poses only


@pytest.mark.parametrize("preset", ["ud", "fb", "sway"])
def test_ours_does_not_lose_to_rjm_on_clean_poses(setup, preset):
    # a clean recording (no noise, poses only): the online noise estimate lets ours' filter
    # follow the samples instead of lagging as if they carried 1 mm of noise
    traj = make_trajectory(preset)
    ours = run_experiment(setup, "ours", traj, CLEAN).run.rms_pos
    rjm = run_experiment(setup, "rjm", traj, CLEAN).run.rms_pos
    fixed = dataclasses.replace(get_method("ours"), name="ours_fixed_noise", overrides=(
        *get_method("ours").overrides, ("kf_adaptive", False)))  # fmt: skip
    lagging = run_experiment(setup, fixed, traj, CLEAN).run.rms_pos
    assert ours <= rjm and ours < 0.5 * lagging


def test_paper_methods_take_the_suits_velocity(setup_no_accel):
    setup = setup_no_accel  # the paper's commands
    traj = make_trajectory("ud")
    paper = get_conditions("paper")
    suit_v = run_experiment(setup, "rjm", traj, paper).run
    fd = run_experiment(setup, "rjm_fd", traj, paper).run
    # finite differences of 1 mm noise: ~85 mm/s of velocity noise against a squat's 25 mm/s,
    # so RJM(fd) sits at the 0.1 rad/s limit, its command jumping from step to step
    assert suit_v.rms_pos < 0.3 * fd.rms_pos
    assert suit_v.rms_command_accel < 0.5 * fd.rms_command_accel


@pytest.mark.parametrize("method", ["ours", "hqp", "rjm"])
def test_late_samples_never_carry_a_joint_past_its_limit(setup, method):
    # random6d drives joint 2 to its lower limit; under the suit's jitter and loss a command
    # stays in force past its period. The position bounds hold for the watchdog's 0.1 s, so
    # no logged row is outside the limits (with a one-period horizon seed 0 had 2 068).
    rec = run_preset(setup, method, "random6d", get_conditions("suit"), seed=0)
    assert rec.run.position_violations == 0 and rec.run.velocity_violations == 0


def test_jitter_never_makes_the_controller_refuse_a_sample(setup):
    # large jitter: samples overtaken by their predecessor's delay still arrive one after the
    # other, so none is refused as "time does not advance"
    jittery = Conditions("jittery", 0.0, 60.0, 0.03, 0.001, 0.2, jitter=0.01, loss=0.05)
    rec = run_experiment(setup, "ours", make_trajectory("fb"), jittery, seed=4)
    from sracomp.compensation.controller import REFUSED_INPUT

    assert not np.any(rec.result.status & int(REFUSED_INPUT))


def test_a_recordings_velocity_channel_is_what_the_file_carried():
    t = np.linspace(0.0, 4.0, 241)
    p = np.column_stack((0.05 * t, 0 * t, 1.2 + 0 * t))
    q = np.tile([1.0, 0, 0, 0], (t.size, 1))
    v = np.tile([0.3, 0.0, 0.0], (t.size, 1))  # deliberately not dp/dt: the file's own value
    sensor = SensorModel(latency=0.0, noise_pos=0, noise_rot=0, velocity=True)
    arr = sensor.arrival_times(3.0)
    poses_only = TorsoTrajectory(t, p, q, recorded=True)
    assert all(s.v is None and s.w is None for s in sensor.measure(poses_only, arr))
    with_v = TorsoTrajectory(t, p, q, v, recorded=True)
    samples = sensor.measure(with_v, arr)
    assert all(s.v == pytest.approx([0.3, 0, 0]) and s.w is None for s in samples)
    # derived trajectories keep the record
    assert not with_v.from_time(1.0).has_w and with_v.in_world(np.eye(3)).has_v
    generated = TorsoTrajectory(t, p, q)  # a preset: its velocities are its truth
    assert all(s.v is not None and s.w is not None for s in sensor.measure(generated, arr))


def _channel_samples(noise_v, noise_w, noise_pos=0.0, noise_rot=0.0, seed=0, rate=60.0):
    """3 s of a closed-form motion — a turn at a constant 0.4 rad/s about a world axis from an
    orientation 90° about x (so Σ_I and the torso frame differ), a 5 cm sway at 0.5 Hz —
    sampled with the exact velocity channel plus white noise, and the poses plus their own."""
    rng = np.random.default_rng(seed)
    axis, rate_w = np.array([0.0, 0.6, 0.8]), 0.4
    r0 = Rotation.from_rotvec([math.pi / 2, 0.0, 0.0])
    out = []
    for t in np.arange(0.0, 3.0, 1.0 / rate):
        p = np.array([0.05 * math.sin(math.pi * t), 0.0, 0.02 * t])
        v = np.array([0.05 * math.pi * math.cos(math.pi * t), 0.0, 0.02])
        rot = Rotation.from_rotvec(rate_w * t * axis) * r0  # world ω = rate_w · axis
        rot = Rotation.from_rotvec(rng.normal(scale=noise_rot, size=3)) * rot
        x, y, z, w = rot.as_quat()
        out.append(TorsoSample(float(t), p + rng.normal(scale=noise_pos, size=3),
                               np.array([w, x, y, z]),
                               v + rng.normal(scale=noise_v, size=3),
                               rate_w * axis + rng.normal(scale=noise_w, size=3)))  # fmt: skip
    return out


def _channel_noise_over(samples):
    """The (linear, angular) channel noise the IMM fuses with, after each sample."""
    est = make_estimator("imm", KalmanTuning(adaptive=True, fuse_velocity=True))
    est.reset(samples[0])
    seen = []
    for s in samples[1:]:
        est.update(s)
        seen.append(est.channel_noise)
    return np.array(seen)


def test_a_velocity_channel_that_disagrees_with_the_poses_is_trusted_as_little_as_it_deserves():
    # a channel with 0.03 m/s and 0.05 rad/s of white noise on clean poses: its measured
    # disagreement is that noise (the closed-form motion's own part is nil at 60 Hz)
    seen = _channel_noise_over(_channel_samples(0.03, 0.05))
    assert seen[-1, 0] == pytest.approx(0.03, rel=0.2)
    assert seen[-1, 1] == pytest.approx(0.05, rel=0.2)


@pytest.mark.parametrize("seed", range(4))
def test_a_consistent_channel_keeps_its_configured_trust_on_noisy_poses(seed):
    # the synthetic conditions' channel (0.01 m/s, 0.1 °/s) on 1 mm / 0.2° poses: the poses'
    # own noise (their share of the disagreement 2 σ², 60× the channel's) never passes for
    # the channel's, at any sample; fails with the increment taken in the torso frame
    # (qmul_conj's order) or the trapezoid's sign flipped
    samples = _channel_samples(0.01, math.radians(0.1), 0.001, math.radians(0.2), seed)
    seen = _channel_noise_over(samples)
    tuning = KalmanTuning()
    assert np.all(seen[:, 0] == tuning.meas_vel) and np.all(seen[:, 1] == tuning.meas_angvel)


V4_TAKE = (Path(__file__).resolve().parents[2] / "shared" / "fixtures" / "real"
           / "upper_body_mvn2019.mvnx")  # fmt: skip


@pytest.mark.skipif(not V4_TAKE.exists(),
                    reason="../shared/fixtures/real is not beside the checkout")  # fmt: skip
def test_a_real_takes_angular_velocity_is_judged_against_its_own_orientations():
    """The real MVN 2019 take: its angularVelocity does not integrate to its orientations. The
    estimator's channel noise after the take is what SciPy's rotations say of the same
    samples — the rotation increments less the channel's trapezoid, 2 × their per-axis mean
    square over dt², from the increment the estimator first judges (its pose-noise estimate
    warms up over ADAPT_WARMUP samples first) — within 15 %, far above the gyroscope's
    0.002 rad/s configured (measured: 0.0414 against 0.0419 rad/s)."""
    from sracomp.io.mvnx import read_torso

    traj = read_torso(V4_TAKE).trajectory
    samples = [TorsoSample(float(t), p, q, v, w)
               for t, p, q, v, w in zip(traj.t, traj.p, traj.q, traj.v, traj.w, strict=True)]
    seen = _channel_noise_over(samples)
    rot = Rotation.from_quat(traj.q[:, [1, 2, 3, 0]])
    dt = np.diff(traj.t)
    e = (rot[1:] * rot[:-1].inv()).as_rotvec() - 0.5 * (traj.w[1:] + traj.w[:-1]) * dt[:, None]
    judged = e[ADAPT_WARMUP - 1:]
    independent = math.sqrt(2.0 * np.mean(judged**2) / np.mean(dt) ** 2)
    assert independent > 10 * KalmanTuning().meas_angvel
    assert seen[-1, 1] == pytest.approx(independent, rel=0.15)

"""Trajectories, presets, sensor model and the torso CSV reader."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sracomp.errors import TrajectoryError, UnknownNameError
from sracomp.io.torso_csv import read_torso_csv
from sracomp.motion.presets import PRESETS, STILL_AFTER, STILL_BEFORE, make_trajectory
from sracomp.motion.sensor import SensorModel
from sracomp.motion.trajectory import TorsoTrajectory

ID = np.array([1.0, 0, 0, 0])


@pytest.mark.parametrize("name", list(PRESETS))
def test_presets_shape(name):
    traj = make_trajectory(name)
    preset = PRESETS[name]
    assert traj.duration == pytest.approx(STILL_BEFORE + preset.duration + STILL_AFTER)
    disp = traj.p - traj.p[0]
    still = (traj.t <= STILL_BEFORE) | (traj.t >= traj.t[-1] - STILL_AFTER)
    assert np.allclose(disp[still], 0.0, atol=1e-9)
    assert np.max(np.abs(disp)) <= 0.1 + 1e-9
    assert np.allclose(traj.w, 0.0) != preset.rotates
    assert np.allclose(traj.q[still], traj.q[0])
    if preset.main_axis is not None:
        amp = np.max(np.abs(disp), axis=0)
        assert np.argmax(amp) == preset.main_axis
    # velocities are consistent with positions
    assert np.allclose(
        np.cumsum(traj.v[:-1] * np.diff(traj.t)[:, None], axis=0)[-1], disp[-1], atol=1e-4
    )


def test_rotation_presets():
    lean = make_trajectory("lean")
    angles = 2 * np.degrees(np.arccos(np.clip(lean.q[:, 0], -1, 1)))
    assert angles.max() == pytest.approx(10.0, abs=0.05)
    # pitching 10° about a point 0.35 m below T8 moves T8 forward by 0.35 sin 10°
    disp = lean.p - lean.p[0]
    assert np.abs(disp[:, 0]).max() == pytest.approx(0.35 * math.sin(math.radians(10)), abs=1e-4)
    assert np.abs(disp[:, 1]).max() < 1e-9
    pitch = 2 * np.arctan2(lean.q[:, 2], lean.q[:, 0])
    assert np.allclose(lean.w[:, 1], np.gradient(pitch, lean.t), atol=1e-6)
    assert np.allclose(lean.w[:, [0, 2]], 0.0, atol=1e-9)
    twist = make_trajectory("twist")
    assert np.allclose(twist.p, twist.p[0])  # about the torso's own vertical axis
    assert 2 * np.degrees(np.arccos(twist.q[:, 0].min())) == pytest.approx(15.0, abs=0.05)
    r6 = make_trajectory("random6d")
    assert np.allclose(make_trajectory("random6d").q, r6.q)
    assert np.abs(r6.p - r6.p[0]).max() <= 0.06 * 1.8  # translation plus the turned offset


def test_preset_amplitudes_and_coupling():
    ud = make_trajectory("ud").p - make_trajectory("ud").p[0]
    assert ud[:, 2].min() == pytest.approx(-0.08, abs=1e-6)
    assert np.abs(ud[:, 0]).max() == pytest.approx(0.25 * 0.08, abs=1e-6)
    lr = make_trajectory("lr").p[:, 1]
    assert lr.max() - lr[0] == pytest.approx(0.10, abs=1e-3)
    rnd = make_trajectory("random3d")
    assert np.allclose(make_trajectory("random3d").p, rnd.p)  # seeded
    assert not np.allclose(make_trajectory("random3d", seed=8).p, rnd.p)
    assert np.all(np.abs(rnd.p - rnd.p[0]).max(axis=0) == pytest.approx(0.08))
    with pytest.raises(UnknownNameError):
        make_trajectory("jump")


def test_heading_turns_the_motion():
    traj = make_trajectory("fb", heading=math.pi / 2)
    disp = traj.p - traj.p[0]
    assert np.abs(disp[:, 1]).max() == pytest.approx(0.10, abs=1e-3)  # forward is world +y
    assert traj.q[0] == pytest.approx([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])


def test_trajectory_validation():
    t = np.array([0.0, 0.1, 0.2])
    p = np.zeros((3, 3))
    q = np.tile(ID, (3, 1))
    with pytest.raises(TrajectoryError, match="non-finite position at sample 1"):
        TorsoTrajectory(t, np.array([[0, 0, 0], [np.nan, 0, 0], [0, 0, 0]]), q)
    with pytest.raises(TrajectoryError, match="not strictly increasing at sample 2"):
        TorsoTrajectory(np.array([0.0, 0.2, 0.1]), p, q)
    with pytest.raises(TrajectoryError, match="zero-norm quaternion"):
        TorsoTrajectory(t, p, np.zeros((3, 4)))
    with pytest.raises(TrajectoryError, match="positions must be"):
        TorsoTrajectory(t, p[:2], q)


def test_interpolation_and_angular_velocity():
    t = np.linspace(0.0, 1.0, 1001)
    angle = 0.5 * t  # 0.5 rad/s about z
    q = np.column_stack((np.cos(angle / 2), 0 * t, 0 * t, np.sin(angle / 2)))
    traj = TorsoTrajectory(t, np.column_stack((t, 0 * t, 0 * t)), q)
    assert np.allclose(traj.w[5:-5], [0, 0, 0.5], atol=1e-6)
    p, qi, v, _ = traj.interpolate(np.array([0.25, 2.0]))
    assert p[0] == pytest.approx([0.25, 0, 0])
    assert qi[0] == pytest.approx([math.cos(0.0625), 0, 0, math.sin(0.0625)], abs=1e-6)
    assert p[1] == pytest.approx([1.0, 0, 0]) and np.all(v[1] == 0)  # still after the end


def test_sensor_latency_noise_and_rate():
    traj = make_trajectory("lr")
    exact = SensorModel(rate=60.0, latency=0.05, noise_pos=0.0, noise_rot=0.0)
    arrivals = exact.arrival_times(traj.duration)
    assert np.allclose(np.diff(arrivals), 1 / 60)
    samples = exact.measure(traj, arrivals)
    k = 600
    true_p, _, _, _ = traj.interpolate(np.array([arrivals[k] - 0.05]))
    assert samples[k].p == pytest.approx(true_p[0]) and samples[k].t == pytest.approx(
        arrivals[k] - 0.05
    )
    assert samples[k].v is None
    noisy = SensorModel(noise_pos=0.001, seed=3).measure(traj, arrivals)
    err = np.array([s.p for s in noisy]) - np.array(
        [s.p for s in SensorModel(noise_pos=0.0, noise_rot=0.0).measure(traj, arrivals)]
    )
    assert np.std(err) == pytest.approx(0.001, rel=0.05)
    ang = [2 * math.acos(min(1.0, abs(s.q[0]))) for s in noisy]
    assert np.sqrt(np.mean(np.square(ang))) == pytest.approx(
        math.radians(0.2) * math.sqrt(3), rel=0.1
    )
    truth = SensorModel(latency=0.0, noise_pos=0, noise_rot=0, true_velocity=True)
    s = truth.measure(traj, arrivals[k : k + 1])[0]
    # the oracle's velocity: the mean over the control period the command will be held
    p0, p1 = traj.interpolate(np.array([arrivals[k], arrivals[k] + 1 / 60]))[0]
    assert s.v == pytest.approx((p1 - p0) * 60)
    assert s.v == pytest.approx(traj.interpolate(np.array([arrivals[k] + 1 / 120]))[2][0], rel=1e-3)


def test_torso_csv(tmp_path):
    path = tmp_path / "walk.csv"
    path.write_text("t,px,py,pz,qw,qx,qy,qz\n0,0,0,1.3,1,0,0,0\n0.1,0.01,0,1.3,1,0,0,0\n")
    traj = read_torso_csv(path)
    assert traj.name == "walk" and traj.p[1] == pytest.approx([0.01, 0, 1.3])
    path.write_text("t,px,py,pz,qw,qx,qy,qz\n0,0,0,1.3,1,0,0,0\n0.1,nan,0,1.3,1,0,0,0\n")
    with pytest.raises(TrajectoryError, match="line 3: column px is not finite"):
        read_torso_csv(path)
    path.write_text("t,px,py,pz,qw,qx,qy,qz\n0,0,0,1.3,1,0,0,0\n0,0,0,1.3,1,0,0,0\n")
    with pytest.raises(TrajectoryError, match="not strictly increasing"):
        read_torso_csv(path)
    path.write_text("t,x,y,z\n0,0,0,0\n")
    with pytest.raises(TrajectoryError, match="missing columns px, py, pz"):
        read_torso_csv(path)
    with pytest.raises(TrajectoryError, match="not found"):
        read_torso_csv(tmp_path / "none.csv")


HEADER = "t,px,py,pz,qw,qx,qy,qz\n"


def csv_rows(t, p=(0, 0, 1.3), q=(1, 0, 0, 0)) -> str:
    return "".join(f"{ti:g},{p[0]},{p[1]},{p[2]},{q[0]},{q[1]},{q[2]},{q[3]}\n" for ti in t)


def test_torso_csv_real_world_shapes(tmp_path):
    """A spreadsheet's byte-order mark is skipped; a row cut off mid-write (a killed
    recording) is left out; a complete but broken last row is still an error."""
    path = tmp_path / "x.csv"
    path.write_bytes(b"\xef\xbb\xbf" + (HEADER + csv_rows([0, 0.1, 0.2])).encode())
    assert len(read_torso_csv(path).t) == 3
    path.write_text(HEADER + csv_rows([0, 0.1, 0.2]) + "0.3,0.01,0")
    assert len(read_torso_csv(path).t) == 3
    path.write_text(HEADER + csv_rows([0, 0.1, 0.2]) + "0.3,0.01,0\n")
    with pytest.raises(TrajectoryError, match="line 5"):
        read_torso_csv(path)


@pytest.mark.parametrize(
    ("rows", "match"),
    [
        (csv_rows(np.arange(20) * 16.7), "line 3: time steps of 16.7 look like milliseconds"),
        (csv_rows([0, 0.1]) + csv_rows([0.2], p=(1e300, 0, 0)), "line 4: torso position"),
        (csv_rows([0, 0.1]) + csv_rows([0.2], q=(2e-6, 0, 0, 0)), "line 4: quaternion norm"),
        (csv_rows([0, 0.1], q=(0.5, 0.5, 0.5, 0.5)) + csv_rows([0.2], q=(1, 1, 0, 0)), "1.41"),
    ],
)
def test_torso_csv_refuses_implausible_content(tmp_path, rows, match):
    path = tmp_path / "bad.csv"
    path.write_text(HEADER + rows)
    with pytest.raises(TrajectoryError, match=match):
        read_torso_csv(path)

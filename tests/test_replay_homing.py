"""Homing on recorded takes: the first still window (position and orientation), a home pose
estimated at the window's end, the gate counting from the last sample, one reference for every
method — the EE's true pose at homing — written where a user can recompute every number."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from sracomp.cli.main import main
from sracomp.errors import TrajectoryError
from sracomp.motion.stillness import StillnessDetector, homing_plan, pose_at_end
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.spatial import quat_from_axis_angle

RATE = 60.0
ID = np.array([1.0, 0.0, 0.0, 0.0])


def moving_start(speed: float = 0.4, t_stop: float = 0.6, duration: float = 6.0):
    """x moves at ``speed`` m/s until ``t_stop``, then the torso stands; it sways from 3.5 s."""
    t = np.arange(0.0, duration, 1.0 / RATE)
    x = speed * np.minimum(t, t_stop) + np.where(t > 3.5, 0.03 * np.sin(2.0 * (t - 3.5)), 0.0)
    p = np.column_stack((x, 0 * t, 1.3 + 0 * t))
    return TorsoTrajectory(t, p, np.tile(ID, (t.size, 1)), name="moving_start")


def write_csv(path, traj: TorsoTrajectory):
    data = np.column_stack((traj.t, traj.p, traj.q))
    np.savetxt(path, data, delimiter=",", header="t,px,py,pz,qw,qx,qy,qz", comments="")
    return path


def test_stillness_needs_position_and_orientation():
    """A torso turning 20°/s at a fixed position is not still: over 0.5 s it turns ±5° about
    the window's mean, beyond the 2° tolerance; the same turn at 2°/s (±0.5°) is still."""
    for rate_deg, expect in ((20.0, False), (2.0, True)):
        det = StillnessDetector(0.5)
        flags = [
            det.add(TorsoSample(k / RATE, np.array([0.0, 0.0, 1.3]),
                                quat_from_axis_angle(np.array([0.0, 0.0, 1.0]),
                                                     math.radians(rate_deg) * k / RATE)))
            for k in range(60)
        ]  # fmt: skip
        assert flags[-1] is expect
        dist, angle = det.motion()
        assert dist == pytest.approx(0.0, abs=1e-12)
        # the window spans 0.5 s: its samples are at most 0.25 s of turn from the mean
        assert angle == pytest.approx(math.radians(rate_deg) * 0.25, rel=0.08)


def test_pose_at_end_follows_a_real_trend_and_averages_noise():
    """Closed forms: a ramp x = 0.02 t (noise-free) is estimated exactly at its end, not at
    its mean; pure noise (σ = 1 mm) gives the window mean (no spurious trend), whose error is
    ~σ/√M; a turn at constant rate is estimated at its end."""
    t = np.arange(30) / RATE
    ramp = [TorsoSample(float(ti), np.array([0.02 * ti, 0.0, 1.3]), ID) for ti in t]
    assert pose_at_end(ramp).p[0] == pytest.approx(0.02 * t[-1], abs=1e-12)
    rng = np.random.default_rng(3)
    errs = []
    for _ in range(200):
        noisy = [TorsoSample(float(ti), np.array([0.0, 0.0, 1.3]) + rng.normal(0, 1e-3, 3), ID)
                 for ti in t]  # fmt: skip
        errs.append(pose_at_end(noisy).p - [0.0, 0.0, 1.3])
    rms = float(np.sqrt(np.mean(np.square(errs))))
    assert rms < 1.3e-3 / math.sqrt(30)  # the mean's σ/√M (0.18 mm), not a line's 2σ/√M
    axis = np.array([0.0, 0.0, 1.0])
    turn = [TorsoSample(float(ti), np.array([0.0, 0.0, 1.3]),
                        quat_from_axis_angle(axis, 0.1 * ti)) for ti in t]  # fmt: skip
    q_end = pose_at_end(turn).q
    assert 2 * math.atan2(q_end[3], q_end[0]) == pytest.approx(0.1 * t[-1], abs=1e-6)


def test_a_take_that_starts_moving_is_homed_when_it_stops_and_compensated(tmp_path, capsys):
    """The issue's case: 0.4 m/s until 0.6 s, then still. Nothing is refused as a jump, the
    home is the first still window's, ours holds the EE within 2 mm of where it was at homing,
    and the RMS recomputed from trajectory.csv's own columns equals metrics.json's."""
    path = write_csv(tmp_path / "start.csv", moving_start())
    code = main(["replay", str(path), "--method", "ours", "--conditions", "recorded",
                 "--out", str(tmp_path / "r"), "--no-figure"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    assert "refused" not in err and "first still" in err
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert 1.0 < metrics["t_home"] < 1.3  # 0.5 s of stillness after 0.6 s (+ the CSV's rate)
    assert metrics["input_faults"]["rejected"] == 0
    assert metrics["indices"]["rms_pos"] < 0.002
    with open(tmp_path / "r" / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    ee = np.array([[float(r[f"ee_p{a}"]) for a in "xyz"] for r in rows])
    ref = np.array([[float(r[f"ref_p{a}"]) for a in "xyz"] for r in rows])
    used = np.array([r["evaluated"] == "1" for r in rows])
    rms = math.sqrt(np.mean(np.sum((ee - ref)[used] ** 2, axis=1)))
    assert rms == pytest.approx(metrics["indices"]["rms_pos"], rel=1e-6)
    assert ref[0] == pytest.approx(metrics["reference"]["ee_p"], abs=1e-8)
    t = np.array([float(r["t"]) for r in rows])
    assert t[used][0] > metrics["reference"]["evaluation_from_s"] - 1e-9
    # the reference is where the EE truly was at homing: the none method's EE, then
    k = int(np.argmax(t >= metrics["t_home"]))
    assert np.linalg.norm(ee[k] - ref[0]) < 0.002


def test_every_method_is_scored_against_the_same_reference(tmp_path, capsys):
    path = write_csv(tmp_path / "start.csv", moving_start())
    refs = {}
    for method in ("none", "rjm", "ours"):
        code = main(["replay", str(path), "--method", method, "--out", str(tmp_path / method),
                     "--no-figure"])  # fmt: skip
        assert code == 0, capsys.readouterr().err
        refs[method] = json.loads((tmp_path / method / "metrics.json").read_text())["reference"]
    for method in ("rjm", "ours"):
        assert refs[method]["ee_p"] == pytest.approx(refs["none"]["ee_p"], abs=1e-9)
        assert refs[method]["t_home"] == refs["none"]["t_home"]


@pytest.mark.parametrize("rate", [60.0, 100.0, 120.0, 240.0])
def test_a_take_still_from_its_start_is_not_said_to_move(rate):
    """No "the torso moves at the start" for a take still from t = 0, whatever its rate (the
    first still window ends a sample or two after 0.5 s, later with a recorder's jittered
    stamps); said for one that starts moving."""
    rng = np.random.default_rng(int(rate))
    t = np.arange(0.0, 3.0, 1.0 / rate) + rng.uniform(-0.2, 0.2, round(3.0 * rate)) / rate
    t[0] = 0.0
    still = TorsoTrajectory(t, np.tile([0.0, 0.0, 1.3], (t.size, 1)), np.tile(ID, (t.size, 1)))
    plan = homing_plan(still, 0.5)
    assert plan.first_still is not None and plan.note(0.5) is None
    x = np.where(t < 1.0, 0.05 * t, 0.05)  # 5 cm/s for a second, then still
    moving = TorsoTrajectory(t, np.column_stack((x, 0 * t, 1.3 + 0 * t)), np.tile(ID, (t.size, 1)))
    note = homing_plan(moving, 0.5).note(0.5)
    assert note is not None and "moves at the start" in note


def test_a_take_never_still_homes_in_motion_at_its_stillest_window(tmp_path, capsys):
    t = np.arange(0.0, 5.0, 1.0 / RATE)
    speed = 0.3 + 0.25 * np.cos(2 * np.pi * t / 5.0)  # slowest (0.05 m/s) at 2.5 s
    x = np.cumsum(speed) / RATE
    traj = TorsoTrajectory(t, np.column_stack((x, 0 * t, 1.3 + 0 * t)),
                           np.tile(ID, (t.size, 1)), name="walk")  # fmt: skip
    plan = homing_plan(traj, 0.5)
    assert plan.first_still is None and 2.6 < plan.stillest < 2.9  # window [~2.25, ~2.75]
    path = write_csv(tmp_path / "walk.csv", traj)
    code = main(["replay", str(path), "--out", str(tmp_path / "w"), "--no-figure"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "never still" in err and "stillest" in err
    metrics = json.loads((tmp_path / "w" / "metrics.json").read_text())
    assert metrics["t_home"] == pytest.approx(plan.stillest, abs=2 / RATE)


def test_home_at_replays_from_there(tmp_path, capsys):
    path = write_csv(tmp_path / "start.csv", moving_start())
    code = main(["replay", str(path), "--home-at", "2.0", "--out", str(tmp_path / "b"),
                 "--no-figure"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    assert "from t = 2 s" in err and "first still" not in err
    metrics = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert metrics["t_home"] == pytest.approx(0.5, abs=1.0 / RATE)
    code = main(["replay", str(path), "--home-at", "-1", "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert code != 0 and "--home-at must be" in err and err.count("\n") == 1


def test_from_time_retimes_and_rejects_past_the_end():
    traj = moving_start()
    cut = traj.from_time(2.5)
    assert cut.t[0] == 0.0 and cut.p[0, 0] == pytest.approx(0.24)
    with pytest.raises(TrajectoryError, match="nothing to replay"):
        traj.from_time(99.0)


def test_replay_refuses_an_absurd_recording_in_any_format(tmp_path, capsys):
    """A BVH whose units were given wrong (millimetres read as metres: a torso 1.3 km up) is
    refused in one line naming the sample, like a CSV or MVNX would be."""
    bvh = tmp_path / "big.bvh"
    frames = "\n".join(f"0 {1300000 + k} 0 0 0 0 0 0 0" for k in range(200))  # 6 + 3 channels
    bvh.write_text(
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Xrotation Yrotation\n JOINT Spine2\n {\n  OFFSET 0 100 0\n  CHANNELS 3 "
        "Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\n"
        f"MOTION\nFrames: 200\nFrame Time: 0.0166667\n{frames}\n"
    )
    code = main(["replay", str(bvh), "--joint", "Spine2", "--units", "m", "--out",
                 str(tmp_path / "r")])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "sample 0" in err[0] and "1 km" in err[0], err
    assert not (tmp_path / "r").exists()


def test_the_gate_counts_from_the_last_sample_not_the_homing_average(setup):
    """Homed from an average 100 mm behind the newest sample (a window in motion): the next
    sample, 5 mm on from the newest, is accepted — judged from the newest (5 mm ≤ 10 mm slack
    + 3 m/s × 1/60 s = 60 mm), not from the average (105 mm, which would be refused)."""
    from sracomp.compensation.controller import CompensationController, ControllerConfig

    ctl = CompensationController(setup.arm, setup.mount, ControllerConfig(solver="rjm"))
    mean = TorsoSample(0.5, np.array([0.0, 0.0, 1.3]), ID)
    last = TorsoSample(0.5, np.array([0.1, 0.0, 1.3]), ID)
    ctl.reset(mean, setup.q0, 0.5, last=last)
    ctl.step(TorsoSample(0.5 + 1 / RATE, np.array([0.105, 0.0, 1.3]), ID), setup.q0,
             0.5 + 1 / RATE)  # fmt: skip
    assert not ctl.status.halted, ctl.status
    ctl.reset(mean, setup.q0, 0.5)  # without `last`: the average is the last accepted pose
    ctl.step(TorsoSample(0.5 + 1 / RATE, np.array([0.105, 0.0, 1.3]), ID), setup.q0,
             0.5 + 1 / RATE)  # fmt: skip
    assert ctl.status.halted

"""Replay's homing window: motion in it is measured, warned about, and --home-at moves it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sracomp.cli.main import main
from sracomp.errors import TrajectoryError
from sracomp.motion.trajectory import TorsoTrajectory

RATE = 60.0


def walk_then_stand(t_still: float = 2.0, duration: float = 6.0) -> TorsoTrajectory:
    """x moves at 0.1 m/s until ``t_still``, then the torso stands; it sways again from 4 s."""
    t = np.arange(0.0, duration, 1.0 / RATE)
    x = 0.1 * np.minimum(t, t_still) + np.where(t > 4.0, 0.02 * np.sin(3.0 * (t - 4.0)), 0.0)
    p = np.column_stack((x, 0 * t, 1.3 + 0 * t))
    return TorsoTrajectory(t, p, np.tile([1.0, 0, 0, 0], (t.size, 1)), name="walk")


def test_window_motion_is_the_largest_distance_from_the_mean():
    traj = walk_then_stand()
    # 0.1 m/s over [0, 0.5]: a ramp of 50 mm, mean at its middle, so 25 mm either side
    assert traj.window_motion(0.0, 0.5) == pytest.approx(0.025, abs=1e-9)
    assert traj.window_motion(2.5, 0.5) == pytest.approx(0.0, abs=1e-12)
    # the first window whose ramp part stays within 10 mm of the mean: [s, s+0.5] with the
    # ramp from s to 2 s covering at most ~20 mm, i.e. s just under 2 s
    s = traj.first_still(0.5, 0.01)
    assert s is not None and 1.7 < s <= 2.0
    assert traj.window_motion(s, 0.5) <= 0.01 < traj.window_motion(s - 0.2, 0.5)


def test_from_time_retimes_and_rejects_past_the_end():
    traj = walk_then_stand()
    cut = traj.from_time(2.5)
    assert cut.t[0] == 0.0 and cut.p[0, 0] == pytest.approx(0.2)
    assert cut.duration == pytest.approx(traj.t[-1] - traj.t[traj.t >= 2.5 - 1e-9][0])
    with pytest.raises(TrajectoryError, match="nothing to replay"):
        traj.from_time(99.0)


def write_csv(path, traj: TorsoTrajectory):
    data = np.column_stack((traj.t, traj.p, traj.q))
    np.savetxt(path, data, delimiter=",", header="t,px,py,pz,qw,qx,qy,qz", comments="")
    return path


def test_replay_warns_about_motion_while_homing_and_home_at_fixes_it(tmp_path, capsys):
    path = write_csv(tmp_path / "walk.csv", walk_then_stand())
    code = main(["replay", str(path), "--out", str(tmp_path / "a"), "--no-figure"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "warning: the torso moved 25.0 mm" in err and "--home-at 1." in err
    hint = float(err.split("--home-at ")[1].split()[0])
    code = main(
        ["replay", str(path), "--home-at", str(hint), "--out", str(tmp_path / "b"), "--no-figure"]
    )
    err = capsys.readouterr().err
    assert code == 0, err
    assert "warning: the torso moved" not in err and f"from t = {hint:g} s" in err
    metrics = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert metrics["t_home"] == pytest.approx(0.5, abs=1.0 / RATE)
    code = main(["replay", str(path), "--home-at", "-1", "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert code != 0 and "--home-at must be" in err and err.count("\n") == 1


def test_replay_refuses_an_absurd_recording_in_any_format(tmp_path, capsys):
    """A BVH whose units were given wrong (millimetres read as metres: a torso 1.3 km up) is
    refused in one line naming the sample, like a CSV or MVNX would be."""
    from sracomp.cli.main import main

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

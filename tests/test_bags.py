"""Bags (rosbags, no ROS): the bridge's TF / link states in ROS 1 and ROS 2 bags, replay, write."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from sracomp.cli.main import main
from sracomp.evaluation.experiments import run_experiment
from sracomp.io.mvnx import frames_from_trajectory, write_mvnx
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import Conditions

pytest.importorskip("rosbags")
from sracomp.io.bags import BagError, read_bag_torso, write_bridge_bag

BAGS = [
    ("s.bag", "tf", "mcap"),
    ("l.bag", "link_states", "mcap"),
    ("ros2_sqlite", "tf", "sqlite3"),
    ("ros2_mcap", "link_states", "mcap"),
]


@pytest.mark.parametrize(("name", "kind", "storage"), BAGS)
def test_bridge_bags_round_trip(tmp_path, name, kind, storage):
    traj = make_trajectory("random6d")
    out = write_bridge_bag(tmp_path / name, traj, kind=kind, storage=storage, rate=120.0)
    got = read_bag_torso(out)
    assert got.source == kind and got.samples == int(traj.duration * 120) + 1
    p, q, v, w = traj.interpolate(traj.t[0] + got.trajectory.t)
    assert np.abs(got.trajectory.p - p).max() < 1e-9
    assert np.abs(np.abs(np.sum(got.trajectory.q * q, axis=1)) - 1).max() < 1e-12
    if kind == "link_states":  # the twist is carried as the velocity
        assert np.abs(got.trajectory.v - v).max() < 1e-9
        assert np.abs(got.trajectory.w - w).max() < 1e-9


def test_ros2_bag_file_inside_its_folder(tmp_path):
    out = write_bridge_bag(tmp_path / "r2", make_trajectory("ud"), storage="mcap")
    (mcap,) = out.glob("*.mcap")
    assert read_bag_torso(mcap).samples == read_bag_torso(out).samples


def test_bag_replay_equals_mvnx_replay(tmp_path, capsys):
    """The same motion recorded as a bag and as an MVNX file gives the same compensation."""
    traj = make_trajectory("lr")
    bag = write_bridge_bag(tmp_path / "lr.bag", traj, rate=60.0)
    mvnx = tmp_path / "lr.mvnx"
    buf = io.StringIO()
    write_mvnx(buf, frames_from_trajectory(traj, rate=60.0), frame_rate=60.0)
    mvnx.write_text(buf.getvalue())
    results = {}
    for label, path in (("bag", bag), ("mvnx", mvnx)):
        out = tmp_path / label
        # rjm_fd: the poses alone (rjm would take the MVNX file's velocities, which TF lacks)
        args = ["replay", str(path), "--method", "rjm_fd", "--out", str(out), "--no-figure"]
        code = main(args)
        assert code == 0, capsys.readouterr().err
        results[label] = json.loads((out / "metrics.json").read_text())["indices"]
    assert results["bag"]["rms_pos"] == pytest.approx(results["mvnx"]["rms_pos"], abs=2e-5)
    assert results["bag"]["max_pos"] == pytest.approx(results["mvnx"]["max_pos"], abs=5e-5)


def test_bag_replay_equals_the_preset_run(setup, tmp_path):
    """Replaying a bag of a preset is the preset run on the same samples."""
    traj = make_trajectory("fb")
    got = read_bag_torso(write_bridge_bag(tmp_path / "fb.bag", traj, rate=120.0))
    cond = Conditions("recorded", 0.0, 120.0, 0.0, 0.0, 0.0)
    from sracomp.motion.trajectory import TorsoTrajectory

    times = got.trajectory.t
    p, q, _, _ = traj.interpolate(traj.t[0] + times)
    direct = TorsoTrajectory(times, p, q, name="fb", recorded=True)  # poses only, as the bag
    a = run_experiment(setup, "ours", got.trajectory, cond).run
    b = run_experiment(setup, "ours", direct, cond).run
    assert a.rms_pos == pytest.approx(b.rms_pos, rel=1e-6)


def test_write_bag_of_a_replay(tmp_path, capsys):
    traj = make_trajectory("sway")
    bag = write_bridge_bag(tmp_path / "in", traj, storage="sqlite3", rate=60.0)
    for target in ("out.bag", "out_ros2"):
        out = tmp_path / ("r_" + target)
        code = main(
            [
                "replay",
                str(bag),
                "--method",
                "rjm",
                "--out",
                str(out),
                "--no-figure",
                "--write-bag",
                str(tmp_path / target),
            ]
        )
        assert code == 0, capsys.readouterr().err
        from rosbags.highlevel import AnyReader

        from sracomp.io.bags import typestore

        with AnyReader(
            [tmp_path / target], default_typestore=typestore(target != "out.bag")
        ) as reader:
            topics = {c.topic: c.msgcount for c in reader.connections}
            js = [c for c in reader.connections if c.topic == "/joint_states"]
            first = next(reader.messages(connections=js))
            msg = reader.deserialize(first[2], js[0].msgtype)
        rows = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
        assert topics["/joint_states"] == topics["/sracomp/ee_pose"] == rows.shape[0]
        assert list(msg.name)[:2] == ["joint_1", "joint_2"]
        assert np.allclose(msg.position, rows[0, 8:14])
        # the written bag replays: its torso TF is the true torso
        assert read_bag_torso(tmp_path / target).samples == rows.shape[0]
    code = main(
        ["replay", str(bag), "--out", str(tmp_path / "x"), "--write-bag", str(tmp_path / "out.bag")]
    )
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert code == 2 and last.startswith("sracomp: error:") and "exists" in last


def test_bad_bags(tmp_path, capsys):
    fake = tmp_path / "fake.bag"
    fake.write_text("not a bag")
    with pytest.raises(BagError, match="cannot read bag"):
        read_bag_torso(fake)
    empty = write_bridge_bag(tmp_path / "other.bag", make_trajectory("ud"), rate=30.0)
    with pytest.raises(BagError, match="no torso samples"):
        read_bag_torso(empty, torso_frame="skeleton_pelvis")
    with pytest.raises(BagError, match="not found"):
        read_bag_torso(tmp_path / "missing.bag")
    code = main(["replay", str(fake), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "cannot read bag" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("kind", "storage"), [("tf", "mcap"), ("link_states", "sqlite3")])
def test_ros2_bridge_bags_read_by_default(tmp_path, kind, storage):
    """A bag shaped like Xsens' ROS 2 bridge's output — the skeleton as a TF tree of segments
    relative to their parents, sent one transform per message, or /link_states of type
    xsens_mvn_msgs/msg/LinkStateArray — read with the defaults: the composed T8 pose equals the
    recorded motion."""
    traj = make_trajectory("random6d")
    out = write_bridge_bag(tmp_path / "b", traj, kind=kind, bridge="ros2", storage=storage)
    got = read_bag_torso(out)
    assert got.source == kind and got.samples == int(traj.duration * 120) + 1
    p, q, _, _ = traj.interpolate(traj.t[0] + got.trajectory.t)
    assert np.abs(got.trajectory.p - p).max() < 1e-9
    assert np.abs(np.abs(np.sum(got.trajectory.q * q, axis=1)) - 1).max() < 1e-12
    if kind == "tf":  # the tree really is a tree: T8's own transform is relative to T12
        from rosbags.highlevel import AnyReader

        with AnyReader([out]) as reader:
            conn, _, raw = next(iter(reader.messages()))
            (tr,) = reader.deserialize(raw, conn.msgtype).transforms
        assert (tr.header.frame_id, tr.child_frame_id) == ("skeleton_t12", "skeleton_t8")
    assert ("/link_states" in got.report) == (kind == "link_states")


def test_bag_errors_list_what_the_bag_holds(tmp_path):
    out = write_bridge_bag(tmp_path / "b", make_trajectory("ud"), bridge="ros2", rate=30.0)
    with pytest.raises(BagError) as err:
        read_bag_torso(out, torso_frame="skeleton_chest4")
    text = str(err.value)
    assert "/tf (tf2_msgs/msg/TFMessage)" in text
    assert "skeleton_t12" in text and "skeleton_t8" in text and "world" in text


@pytest.mark.parametrize(("kind", "storage"), [("tf", "mcap"), ("link_states", "sqlite3")])
def test_a_ros2_bridge_bag_carries_the_wearers_segments(tmp_path, kind, storage):
    """Every segment the ROS 2 bridge sends (a TF tree composed up to the world, or link states
    in the world): the wearer's neck, head and arm links are the frames that were written, the
    head's orientation with them; the ROS 1 bridge's bag (T8 alone) carries none."""
    from sracomp.io.mvnx import MVN_SEGMENTS, frames_from_trajectory
    from sracomp.motion.trajectory import BODY_SEGMENTS

    traj = make_trajectory("random6d")
    out = write_bridge_bag(tmp_path / "b", traj, kind=kind, bridge="ros2", storage=storage)
    got = read_bag_torso(out).trajectory
    frames = list(frames_from_trajectory(traj, rate=120.0))
    want = np.array([[fr.position[MVN_SEGMENTS.index(s)] for s in BODY_SEGMENTS] for fr in frames])
    head = np.array([fr.orientation[MVN_SEGMENTS.index("Head")] for fr in frames])
    assert got.segments.shape == want.shape and np.abs(got.segments - want).max() < 1e-9
    assert np.abs(np.abs(np.sum(got.head_q * head, axis=1)) - 1.0).max() < 1e-12
    assert "the wearer's Neck, Head, RightUpperArm" in read_bag_torso(out).report
    assert read_bag_torso(write_bridge_bag(tmp_path / "r1.bag", traj)).trajectory.segments is None

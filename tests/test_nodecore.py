"""What the ROS 1 and ROS 2 nodes share (sracomp.app.node), without any ROS."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from sracomp.app.node.build import build_node
from sracomp.app.node.options import NODE_DEFAULTS
from sracomp.app.node.sources import FUTURE_TOLERANCE, JointStateBuffer, NewestSample
from sracomp.errors import ConfigError
from sracomp.motion.trajectory import TorsoSample


def sample(t: float) -> TorsoSample:
    return TorsoSample(t, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))


def test_a_stamp_from_the_future_is_refused_and_does_not_block_later_samples():
    now = [100.0]
    src = NewestSample(ros_now=lambda: now[0])
    src.offer(sample(100.0), 0.0)
    assert src.poll(0.0).t == 100.0
    src.offer(sample(100.0 + 1e6), 0.0)  # one TF stamped 10⁶ s ahead
    src.offer(sample(100.0 + FUTURE_TOLERANCE + 0.01), 0.0)
    assert src.poll(0.0) is None and src.future == 2
    now[0] = 100.02
    src.offer(sample(100.02), 0.0)  # the true samples after it are followed
    assert src.poll(0.0).t == 100.02
    src.offer(sample(100.01), 0.0)  # a stamp that goes back is dropped
    assert src.poll(0.0) is None and src.dropped == 1


def test_joint_states_reordered_and_stale_ones_withheld():
    clock = [0.0]
    js = JointStateBuffer(["a", "b", "c"], clock=lambda: clock[0], max_age=0.1)
    js.offer(["c", "a", "b", "gripper"], [3.0, 1.0, 2.0, 9.0])
    assert np.array_equal(js.latest(), [1.0, 2.0, 3.0])
    js.offer(["a", "b"], [0.0, 0.0])  # a joint missing: not used
    assert js.incomplete == 1 and np.array_equal(js.latest(), [1.0, 2.0, 3.0])
    clock[0] = 0.2
    assert js.latest() is None and js.stale == 1


@pytest.mark.parametrize(
    ("name", "value", "needle"),
    [("rate", "abc", "rate must be a number"), ("rate", float("nan"), "rate must be a finite"),
     ("timeout", -1.0, "timeout must be a finite"), ("robot", 5, "robot must be a string")],
)  # fmt: skip
def test_node_parameters_of_the_wrong_type_are_config_errors(name, value, needle):
    args = argparse.Namespace(**{**NODE_DEFAULTS, name: value})
    with pytest.raises(ConfigError, match=needle):
        build_node(args)


def test_link_state_torso_picks_the_torso_and_reorders_the_quaternion():
    from types import SimpleNamespace as Ns

    from sracomp.app.node.sources import LinkStatesTorso

    def state(name, x):
        return Ns(
            header=Ns(frame_id=name, stamp=Ns(sec=3, nanosec=500_000_000)),
            pose=Ns(position=Ns(x=x, y=2.0, z=3.0), orientation=Ns(x=0.1, y=0.2, z=0.3, w=0.9)),
            twist=Ns(linear=Ns(x=4.0, y=5.0, z=6.0), angular=Ns(x=7.0, y=8.0, z=9.0)),
        )

    src = LinkStatesTorso("skeleton_t8", clock=lambda: 0.0)
    src.on_states([state("skeleton_pelvis", 9.0), state("/T8", 1.0)])
    s = src.poll(0.0)
    assert s.t == 3.5 and np.array_equal(s.p, [1.0, 2.0, 3.0])
    assert np.array_equal(s.q, [0.9, 0.1, 0.2, 0.3])  # ROS x, y, z, w → w, x, y, z
    assert np.array_equal(s.v, [4.0, 5.0, 6.0]) and np.array_equal(s.w, [7.0, 8.0, 9.0])


def test_the_forward_controllers_parameters_are_judged_against_the_arm():
    """ros2_control's ForwardCommandController parameters: the URDF's joints in order and a
    velocity interface pass; another order, other joints or a position interface refuse; a
    controller without them is unchecked."""
    from sracomp.app.node.controller_check import controller_namespace, judge_controller

    def controller_node_of(topic: str) -> str | None:  # ROS 2's ~/commands
        return controller_namespace(topic, "/commands")

    names = ["j1", "j2", "j3"]
    assert judge_controller(names, {"joints": names, "interface_name": "velocity"})[0] is True
    assert judge_controller(names, {"joints": names, "interface_name": None})[0] is True
    assert (
        judge_controller(names, {"joints": names[::-1], "interface_name": "velocity"})[0] is False
    )
    assert judge_controller(names, {"joints": names[:2], "interface_name": "velocity"})[0] is False
    verdict, why = judge_controller(names, {"joints": names, "interface_name": "position"})
    assert verdict is False and "position" in why
    assert judge_controller(names, {"joints": None, "interface_name": None})[0] is None
    assert (
        controller_node_of("/forward_velocity_controller/commands")
        == "/forward_velocity_controller"
    )
    assert controller_node_of("/arm/fvc/commands") == "/arm/fvc"
    assert controller_node_of("/cmd_vel") is None and controller_node_of("/commands") is None
    # ROS 1's ros_control group controllers take ~command
    assert controller_namespace("/joint_group_velocity_controller/command", "/command") == (
        "/joint_group_velocity_controller")  # fmt: skip
    assert controller_namespace("/joint_group_velocity_controller/commands", "/command") is None


def _node_args(**given: object) -> argparse.Namespace:
    return argparse.Namespace(**{**NODE_DEFAULTS, **given})


def test_a_node_takes_every_robot_option_run_takes(tmp_path):
    """--velocity-limit, --q0, --target, --mount-offset and --config's [mount] reach the node's
    arm, mount and posture, as they reach run's (the one builder)."""
    from sracomp.app.options import RobotOptions
    from sracomp.app.setup import build_setup, mount_of
    from sracomp.kinematics.mount import Mount

    config = tmp_path / "mount.toml"
    config.write_text("[mount]\nside = \"right\"\np_hb = [0.02, -0.20, 0.30]\n"
                      "q_hb = [0.7071067811865476, 0.0, 0.0, 0.7071067811865476]\n")  # fmt: skip
    q0 = "0.1,0.5,2.0,0.2,0.3,0.1"
    node = build_node(_node_args(velocity_limit="0.5", q0=q0, config=str(config),
                                 mount_offset="0.01,0,0"))  # fmt: skip
    assert np.allclose(node.arm.limits.velocity, 0.5)
    assert np.allclose(node.q0, [float(x) for x in q0.split(",")])
    assert np.allclose(node.mount.p_hb, [0.03, -0.20, 0.30])  # the file's, shifted
    assert not np.allclose(node.mount.r_hb, Mount.preset("right").r_hb)
    options = RobotOptions(config=str(config), mount_offset="0.01,0,0")
    assert np.allclose(mount_of(options).p_hb, node.mount.p_hb)
    with pytest.raises(ConfigError, match="exceeds the URDF's limit"):
        build_node(_node_args(velocity_limit="99"))
    with pytest.raises(ConfigError, match="inside the wearer's torso"):
        build_node(_node_args(target="0,0,0"))
    target = build_setup(RobotOptions(target="0.35,-0.1,0.1"), warm=False)
    assert target.posture is not None


def test_a_simulated_driver_builds_the_nodes_mount_and_posture(tmp_path):
    from sracomp.app.node.driver import driver_setup

    config = tmp_path / "mount.toml"
    config.write_text("[mount]\nside = \"right\"\np_hb = [0.02, -0.20, 0.30]\n"
                      "q_hb = [0.7071067811865476, 0.0, 0.0, 0.7071067811865476]\n")  # fmt: skip
    given = {"config": str(config), "mount_offset": "0,0.01,0"}
    node = build_node(_node_args(**given))
    driver = driver_setup(_node_args(**given, command_timeout=0.2), lambda _text: None)
    assert np.array_equal(driver.mount.p_hb, node.mount.p_hb)
    assert np.array_equal(driver.mount.r_hb, node.mount.r_hb)
    assert np.array_equal(driver.q0, node.q0)
    with pytest.raises(ConfigError, match="command_timeout must be a finite number > 0"):
        driver_setup(_node_args(command_timeout=0.0), lambda _text: None)


def test_every_option_of_every_ros_program_has_a_help_line():
    import importlib

    from sracomp.app.node.options import OPTION_HELP, option_parser

    programs = ["ros1.node", "ros1.sim_driver", "ros1.tf_player", "ros2.node",
                "ros2.sim_driver", "ros2.player", "ros2.record"]  # fmt: skip
    for name in programs:
        module = importlib.import_module(f"sracomp.{name}")
        missing = [k for k in module.DEFAULTS if not OPTION_HELP.get(k)]
        assert not missing, f"{name}: no help for {missing}"
        text = option_parser(name, module.__doc__, module.DEFAULTS).format_help()
        assert "(default:" in text


def _bridge_update(stamp, head_stamp=None):
    """One update of the ROS 2 bridge's TF tree (23 transforms relative to their parents, the
    world poses of a rigid stand-in body) as the sources receive them, the head's transform
    stamped ``head_stamp`` when given; and the world positions and orientations."""
    from sracomp.io.mvnx import MVN_SEGMENTS, frames_from_trajectory
    from sracomp.io.ros_messages import BRIDGE2_PARENT_INDEX, BRIDGE_FRAMES
    from sracomp.io.tftree import relative_to_parents
    from sracomp.motion.presets import make_trajectory

    fr = next(iter(frames_from_trajectory(make_trajectory("random6d"), rate=60.0)))
    p_rel, q_rel = relative_to_parents(fr.position, fr.orientation, BRIDGE2_PARENT_INDEX)
    links = []
    for k, child in enumerate(BRIDGE_FRAMES):
        parent = "world" if BRIDGE2_PARENT_INDEX[k] < 0 else BRIDGE_FRAMES[BRIDGE2_PARENT_INDEX[k]]
        at = head_stamp if (child == "skeleton_head" and head_stamp is not None) else stamp
        links.append((parent, child, at, p_rel[k], q_rel[k]))
    assert MVN_SEGMENTS[6] == "Head"
    return links, fr.position, fr.orientation


def test_tf_and_link_states_sources_carry_the_wearers_segments():
    """Live, from the ROS 2 bridge's TF tree: the sample carries the neck, head and arm links'
    world positions and the head's orientation; a head transform of an older update is not
    followed (NaN: the standard head stands in). From link states: the same segments."""
    from types import SimpleNamespace as Ns

    from sracomp.app.node.sources import LinkStatesTorso, TfTorso
    from sracomp.io.mvnx import MVN_SEGMENTS
    from sracomp.motion.trajectory import BODY_SEGMENTS

    cols = [MVN_SEGMENTS.index(s) for s in BODY_SEGMENTS]
    links, pos, ori = _bridge_update(5.0)
    src = TfTorso("world", "skeleton_t8", clock=lambda: 0.0)
    src.on_links(links)
    s = src.poll(0.0)
    assert np.abs(s.segments - pos[cols]).max() < 1e-12
    assert np.abs(abs(float(s.head_q @ ori[MVN_SEGMENTS.index("Head")])) - 1.0) < 1e-12
    assert {"skeleton_head", "skeleton_right_shoulder"} <= src.wanted()
    src.on_links(links)  # the same update again: its stamp does not advance, counted as dropped
    assert src.dropped == 1 and src.poll(0.0) is None
    src.on_links(_bridge_update(5.1, head_stamp=5.0)[0])
    s = src.poll(0.0)
    head = BODY_SEGMENTS.index("Head")
    assert np.isnan(s.segments[head]).all() and s.head_q is None
    assert np.isfinite(np.delete(s.segments, head, axis=0)).all()

    def state(name, k):
        p, q = pos[k], ori[k]
        return Ns(header=Ns(frame_id=name, stamp=Ns(sec=5, nanosec=0)),
                  pose=Ns(position=Ns(x=p[0], y=p[1], z=p[2]),
                          orientation=Ns(w=q[0], x=q[1], y=q[2], z=q[3])),
                  twist=Ns(linear=Ns(x=0, y=0, z=0), angular=Ns(x=0, y=0, z=0)))  # fmt: skip

    from sracomp.io.ros_messages import BRIDGE_FRAMES

    states = LinkStatesTorso("skeleton_t8", clock=lambda: 0.0)
    states.on_states([state(f, k) for k, f in enumerate(BRIDGE_FRAMES)])
    assert np.abs(states.poll(0.0).segments - pos[cols]).max() < 1e-12

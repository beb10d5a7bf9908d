"""A bridge player (ROS 2): a preset or a recording published as Xsens' ROS 2 bridge does.

``/tf``: the 23 segments as the bridge's tree — ``world`` → ``skeleton_pelvis``, every other
segment relative to its kinematic parent, one message per transform, all stamped alike
(``--tf-shape tree``, the default) — or ``world`` → ``skeleton_<segment>`` directly
(``--tf-shape direct``, as the ROS 1 bridge does); with ``--link-states`` also ``/link_states``
(``xsens_mvn_msgs/LinkStateArray``, every segment's world pose, twist and acceleration). At
``rate`` (100 Hz, the bridge's ``update_frequency``), stamped with the current ROS time. The
torso (T8) carries the motion; for a preset the other segments are a rigid stand-in. So the
compensation node can be tried without a suit.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from sracomp.io.ros_messages import (
    BRIDGE2_PARENT_INDEX,
    BRIDGE_FRAMES,
    ROS2_LINK_STATES_TOPIC,
    WORLD_FRAME,
)

DEFAULTS: dict[str, Any] = {
    "preset": "ud",
    "recording": "",  # MVNX, CSV, BVH, C3D or bag (sracomp replay reads the same)
    "rate": 100.0,
    "world_frame": WORLD_FRAME,
    "tf_shape": "tree",
    "link_states": False,
    "link_states_topic": ROS2_LINK_STATES_TOPIC,
    "loop": False,
    "duration": 0.0,
}


def link_state_array(stamp: Any, frame: Any, world: str) -> Any:
    """Every segment of one frame as xsens_mvn_msgs/LinkStateArray (world poses)."""
    from xsens_mvn_msgs.msg import LinkState, LinkStateArray

    from sracomp.ros2.rclio import set_quat, set_vec

    states = []
    for k, name in enumerate(BRIDGE_FRAMES):
        s = LinkState()
        s.header.stamp, s.header.frame_id = stamp, name
        set_vec(s.pose.position, frame.position[k])
        set_quat(s.pose.orientation, frame.orientation[k])
        if frame.velocity is not None:
            set_vec(s.twist.linear, frame.velocity[k])
        if frame.angular_velocity is not None:
            set_vec(s.twist.angular, frame.angular_velocity[k])
        if frame.acceleration is not None:
            set_vec(s.accel.linear, frame.acceleration[k])
        states.append(s)
    msg = LinkStateArray(states=states)
    msg.header.stamp, msg.header.frame_id = stamp, world
    return msg


def tf_messages(stamp: Any, frame: Any, world: str, shape: str) -> list[Any]:
    """One frame's TF messages: the bridge's tree (one message per transform, root first) or
    one direct message, all stamped ``stamp``."""
    from tf2_msgs.msg import TFMessage

    from sracomp.io.tftree import relative_to_parents
    from sracomp.ros2.rclio import transform_msg

    if shape == "direct":
        return [TFMessage(transforms=[
            transform_msg(world, name, stamp, frame.position[k], frame.orientation[k])
            for k, name in enumerate(BRIDGE_FRAMES)])]  # fmt: skip
    p_rel, q_rel = relative_to_parents(frame.position, frame.orientation, BRIDGE2_PARENT_INDEX)
    return [
        TFMessage(transforms=[transform_msg(
            world if BRIDGE2_PARENT_INDEX[k] < 0 else BRIDGE_FRAMES[BRIDGE2_PARENT_INDEX[k]],
            BRIDGE_FRAMES[k], stamp, p_rel[k], q_rel[k])])
        for k in range(len(BRIDGE_FRAMES))
    ]  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """Play until the motion ends (or forever with --loop) or a stop signal."""
    from sracomp.app.node.driver import playback
    from sracomp.errors import ConfigError, SracompError
    from sracomp.io.mvnx import frames_from_trajectory
    from sracomp.io.recordings import load_recording
    from sracomp.motion.presets import make_trajectory
    from sracomp.ros2.rclio import BackgroundSpin, give_up, plain_node, start_program

    try:
        node, args, stop = start_program("sracomp ros2 play", __doc__, DEFAULTS, argv,
                                         plain_node("sracomp_bridge_player"))  # fmt: skip
    except SracompError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from tf2_msgs.msg import TFMessage
    from xsens_mvn_msgs.msg import LinkStateArray

    try:
        if args.tf_shape not in ("tree", "direct"):
            raise ConfigError(f"tf_shape must be tree or direct, not {args.tf_shape!r}")
        if not float(args.rate) > 0.0:
            raise ConfigError("rate must be > 0")
        traj = (load_recording(args.recording, "T8")[0] if args.recording
                else make_trajectory(args.preset))  # fmt: skip
    except SracompError as exc:
        return give_up(node, "sracomp play", exc)
    rate = float(args.rate)
    frames = list(frames_from_trajectory(traj, rate=rate))
    # every frame's TF messages built before the clock starts, only stamped when sent: the
    # player's own CPU is not the node's latency (the real bridge, in C++, sends in µs)
    tf_frames = [tf_messages(None, fr, args.world_frame, args.tf_shape) for fr in frames]
    tf_pub = node.create_publisher(TFMessage, "/tf", 100)
    ls_pub = (node.create_publisher(LinkStateArray, args.link_states_topic, 10)
              if args.link_states else None)  # fmt: skip
    spin = BackgroundSpin(node)
    node.get_logger().info(f"sracomp play: {traj.name} ({traj.duration:.1f} s) at {rate:g} Hz, "
                           f"TF as a {args.tf_shape}")  # fmt: skip
    next_at = time.monotonic()
    try:
        for k in playback(len(frames), args.loop, float(args.duration), time.monotonic,
                          lambda: stop[0]):  # fmt: skip
            stamp = node.get_clock().now().to_msg()
            for msg in tf_frames[k]:
                for tr in msg.transforms:
                    tr.header.stamp = stamp
                tf_pub.publish(msg)
            if ls_pub is not None:
                ls_pub.publish(link_state_array(stamp, frames[k], args.world_frame))
            next_at += 1.0 / rate
            time.sleep(max(0.0, next_at - time.monotonic()))
    finally:
        spin.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A TF player (ROS 1): a preset or an MVNX recording as the Xsens bridge publishes it.

Publishes on ``/tf`` one transform ``world`` → ``skeleton_<link>`` per MVN segment, in the
bridge's frame names (the torso, ``skeleton_t8``, carries the motion; for a preset the other
segments are a rigid stand-in), at ``rate`` (default 120 Hz, the bridge's loop), stamped with
the current ROS time. With ``--link-states`` it also publishes ``/xsens/link_states`` with the
torso's pose and twist. So the compensation node can be tried without a suit.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from sracomp.io.ros_messages import BRIDGE_FRAMES, LINK_STATES_TOPIC, TORSO_FRAME, WORLD_FRAME

DEFAULTS: dict[str, Any] = {
    "preset": "ud",
    "mvnx": "",
    "rate": 120.0,
    "world_frame": WORLD_FRAME,
    "loop": False,
    "link_states": False,
    "duration": 0.0,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Play until the motion ends (or forever with --loop) or ROS shuts down."""
    from tf2_msgs.msg import TFMessage

    from sracomp.app.node.driver import playback
    from sracomp.app.node.options import option_parser
    from sracomp.errors import SracompError
    from sracomp.io.mvnx import MVN_SEGMENTS, frames_from_trajectory, read_torso
    from sracomp.motion.presets import make_trajectory
    from sracomp.ros1.rosio import (
        import_rospy,
        link_state_classes,
        start_node,
        transform_msg,
    )

    rospy = import_rospy()
    options = option_parser("sracomp ros play", __doc__, DEFAULTS)
    args, stop = start_node(rospy, "sracomp_tf_player", options, DEFAULTS, argv)
    try:
        traj = read_torso(args.mvnx).trajectory if args.mvnx else make_trajectory(args.preset)
    except SracompError as exc:
        rospy.logfatal(f"sracomp play: {exc}")
        return 2
    rate_hz = float(args.rate)
    frames = list(frames_from_trajectory(traj, rate=rate_hz))
    t8 = MVN_SEGMENTS.index("T8")
    pub = rospy.Publisher("/tf", TFMessage, queue_size=100, tcp_nodelay=True)
    ls_pub, ls_classes = None, None
    if args.link_states:
        ls_classes = link_state_classes()
        ls_pub = rospy.Publisher(LINK_STATES_TOPIC, ls_classes[0], queue_size=100, tcp_nodelay=True)
    rate = rospy.Rate(rate_hz)
    rospy.loginfo(f"sracomp play: {traj.name} ({traj.duration:.1f} s) at {rate_hz:g} Hz on /tf")
    for k in playback(len(frames), args.loop, float(args.duration), rospy.get_time,
                      lambda: stop[0] or rospy.is_shutdown()):  # fmt: skip
        fr = frames[k]
        stamp = rospy.Time.now()
        msg = TFMessage(
            transforms=[
                transform_msg(args.world_frame, name, stamp, fr.position[i], fr.orientation[i])
                for i, name in enumerate(BRIDGE_FRAMES)
            ]
        )
        pub.publish(msg)
        if ls_pub is not None and ls_classes is not None:
            _publish_link_state(ls_pub, ls_classes, stamp, fr, t8)
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break
    rospy.signal_shutdown("sracomp play stopped")
    return 0


def _publish_link_state(
    pub: Any, classes: tuple[type, type], stamp: Any, frame: Any, t8: int
) -> None:
    """The torso as a one-state LinkStateArray (pose and twist), as the bridge would send it."""
    array_cls, state_cls = classes
    s = state_cls()
    s.header.stamp = stamp
    s.header.frame_id = TORSO_FRAME
    p, q = frame.position[t8], frame.orientation[t8]
    s.pose.position.x, s.pose.position.y, s.pose.position.z = (float(x) for x in p)
    o = s.pose.orientation
    o.w, o.x, o.y, o.z = (float(x) for x in q)
    if frame.velocity is not None:
        s.twist.linear.x, s.twist.linear.y, s.twist.linear.z = (
            float(x) for x in frame.velocity[t8]
        )
    if frame.angular_velocity is not None:
        s.twist.angular.x, s.twist.angular.y, s.twist.angular.z = (
            float(x) for x in frame.angular_velocity[t8]
        )
    msg = array_cls(states=[s])
    msg.header.stamp = stamp
    msg.header.frame_id = WORLD_FRAME
    pub.publish(msg)


if __name__ == "__main__":
    sys.exit(main())

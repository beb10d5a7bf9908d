"""A simulated arm driver (ROS 1): integrates the velocity commands, publishes the joints and TF.

For tests and demos on one machine without hardware: subscribes to the group velocity
controller's command topic (``std_msgs/Float64MultiArray``, joints in URDF order), integrates it
within the arm's speed and position limits (a command older than ``command_timeout`` counts as
zero, as ros_control's velocity controllers stop on a stale command), publishes
``/joint_states`` at ``rate`` and, on TF, the mount (``skeleton_t8`` → the arm's base frame,
static) and the EE (base frame → EE frame), so ``world`` → EE is the EE in the world.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from sracomp.app.nodecore import driver_setup, write_joints_log
from sracomp.app.options import robot_defaults
from sracomp.io.ros_messages import DEFAULT_COMMAND_TOPIC, TORSO_FRAME

#: The node's robot options (the same arm, mount and posture as the node from the same
#: options: a calibrated ``[mount]`` in ``config`` is broadcast too) and the driver's own.
DEFAULTS: dict[str, Any] = {
    **robot_defaults(),
    "torso_frame": TORSO_FRAME,
    "command_topic": DEFAULT_COMMAND_TOPIC,
    "joint_states_topic": "/joint_states",
    "rate": 250.0,
    "command_timeout": 0.2,
    "joints_log": "",  # a JSON file: the joints at every tick (time.monotonic s, rad)
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the simulated driver until ROS shuts down."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from sracomp.app.nodecore import option_parser
    from sracomp.errors import SracompError
    from sracomp.ros1.rosio import import_rospy, start_node, transform_msg
    from sracomp.spatial import matrix_to_quat

    rospy = import_rospy()
    import tf2_ros

    options = option_parser("sracomp ros driver", __doc__, DEFAULTS)
    args = start_node(rospy, "sracomp_sim_driver", options, DEFAULTS, argv)
    try:
        setup = driver_setup(args, rospy.loginfo)
    except SracompError as exc:
        rospy.logfatal(f"sracomp driver: {exc}")
        return 2
    arm, mount, q = setup.arm, setup.mount, setup.q0.copy()
    lim = arm.limits
    lock = threading.Lock()
    state = {"cmd": np.zeros(arm.n), "stamp": -1e9}

    def on_command(msg: Any) -> None:
        data = np.asarray(msg.data, dtype=np.float64)
        if data.shape != (arm.n,) or not np.all(np.isfinite(data)):
            rospy.logwarn_throttle(5.0, f"ignoring a command of {data.shape[0]} values")
            return
        with lock:
            state["cmd"] = data
            state["stamp"] = rospy.get_time()

    rospy.Subscriber(
        args.command_topic, Float64MultiArray, on_command, queue_size=10, tcp_nodelay=True
    )
    js_pub = rospy.Publisher(args.joint_states_topic, JointState, queue_size=10)
    broadcaster = tf2_ros.TransformBroadcaster()
    static = tf2_ros.StaticTransformBroadcaster()
    static.sendTransform(
        transform_msg(
            args.torso_frame,
            arm.base_frame,
            rospy.Time.now(),
            mount.p_hb,
            matrix_to_quat(mount.r_hb),
        )
    )
    ws = arm.workspace()
    rate = rospy.Rate(float(args.rate))
    last = rospy.get_time()
    rospy.loginfo(f"sracomp driver: simulated {arm.name} ({arm.n} joints) on {args.command_topic}")
    log: list[list[float]] | None = [] if args.joints_log else None
    while not rospy.is_shutdown():
        now = rospy.get_time()
        dt = max(0.0, now - last)
        last = now
        with lock:
            fresh = now - state["stamp"] <= float(args.command_timeout)
            cmd = state["cmd"] if fresh else np.zeros(arm.n)
        qdot = np.clip(cmd, -lim.velocity, lim.velocity)
        q = np.clip(q + qdot * dt, lim.lower, lim.upper)
        if log is not None:
            log.append([time.monotonic(), *q.tolist()])
        stamp = rospy.Time.now()
        js = JointState(name=list(arm.joint_names), position=q.tolist(), velocity=qdot.tolist())
        js.header.stamp = stamp
        js_pub.publish(js)
        arm.update_pose(q, ws)
        broadcaster.sendTransform(
            transform_msg(arm.base_frame, arm.ee_frame, stamp, ws.p, matrix_to_quat(ws.rot))
        )
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break
    if log is not None and (failed := write_joints_log(args.joints_log, arm.joint_names, log)):
        rospy.logerr(f"sracomp driver: {failed}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

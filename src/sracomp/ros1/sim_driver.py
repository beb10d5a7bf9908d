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
from collections.abc import Sequence
from typing import Any

from sracomp.app.node.controller_check import controller_namespace
from sracomp.app.node.driver import SimulatedJoints, driver_setup, write_joints_log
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

    from sracomp.app.node.options import option_parser
    from sracomp.errors import SracompError
    from sracomp.ros1.rosio import import_rospy, start_node, transform_msg
    from sracomp.spatial import matrix_to_quat

    rospy = import_rospy()
    import tf2_ros

    options = option_parser("sracomp ros driver", __doc__, DEFAULTS)
    args, stop = start_node(rospy, "sracomp_sim_driver", options, DEFAULTS, argv)
    try:
        setup = driver_setup(args, rospy.loginfo)
    except SracompError as exc:
        rospy.logfatal(f"sracomp driver: {exc}")
        return 2
    arm, mount, q = setup.arm, setup.mount, setup.q0.copy()
    joints = SimulatedJoints(arm, q, float(args.command_timeout), rospy.get_time,
                             log=bool(args.joints_log))  # fmt: skip

    def on_command(msg: Any) -> None:
        if not joints.offer(msg.data):
            rospy.logwarn_throttle(5.0, f"ignoring a command of {len(msg.data)} values "
                                   "(or not finite)")  # fmt: skip

    rospy.Subscriber(
        args.command_topic, Float64MultiArray, on_command, queue_size=10, tcp_nodelay=True
    )
    # as ros_control's group velocity controller would: its joints and type on the parameter
    # server, under the controller's name (the node checks them before it commands)
    ns = controller_namespace(args.command_topic, "/command")
    if ns is not None:
        rospy.set_param(f"{ns}/joints", list(arm.joint_names))
        rospy.set_param(f"{ns}/type", "velocity_controllers/JointGroupVelocityController")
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
    rospy.loginfo(f"sracomp driver: simulated {arm.name} ({arm.n} joints) on {args.command_topic}")
    joints.tick(rospy.get_time())
    while not (stop[0] or rospy.is_shutdown()):
        qdot = joints.tick(rospy.get_time())
        stamp = rospy.Time.now()
        js = JointState(name=list(arm.joint_names), position=joints.q.tolist(),
                        velocity=qdot.tolist())  # fmt: skip
        js.header.stamp = stamp
        js_pub.publish(js)
        arm.update_pose(joints.q, ws)
        broadcaster.sendTransform(
            transform_msg(arm.base_frame, arm.ee_frame, stamp, ws.p, matrix_to_quat(ws.rot))
        )
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break
    log = joints.log
    if log is not None and (failed := write_joints_log(args.joints_log, arm.joint_names, log)):
        rospy.logerr(f"sracomp driver: {failed}")
    rospy.signal_shutdown("sracomp driver stopped")
    return 0


if __name__ == "__main__":
    sys.exit(main())

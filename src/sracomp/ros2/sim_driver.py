"""A simulated arm driver (ROS 2), shaped like ros2_control with a forward velocity controller.

For tests and demos without hardware: subscribes to ``/forward_velocity_controller/commands``
(``std_msgs/Float64MultiArray``, joints in the URDF's order, as
``forward_command_controller/ForwardCommandController`` takes them), integrates the command
within the arm's speed and position limits — a command older than ``command_timeout`` counts as
zero, as a real driver's stale-command stop does — and publishes ``/joint_states`` at ``rate``
(1 kHz by default, a ros2_control update rate) and, on TF, the mount (``skeleton_t8`` → the
arm's base frame, on ``/tf_static``) and the EE (base frame → EE frame), so that ``world`` → EE
is the EE in the world. A command of the wrong length or with a non-finite value is ignored and
counted, never integrated. Beside it runs the controller's node (``/forward_velocity_controller``)
with the parameters a ``ForwardCommandController`` has (``joints``, ``interface_name``), which
the compensation node reads to check its joint order. ``joints_log``: a JSON file written at
exit with the joints at every tick (``time.monotonic`` s, rad) — the arm's ground truth for
the compensation node's ``steps_log``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from sracomp.app.node.driver import SimulatedJoints, driver_setup, write_joints_log
from sracomp.app.options import robot_defaults
from sracomp.io.ros_messages import ROS2_COMMAND_TOPIC, TORSO_FRAME

#: The node's robot options (the same arm, mount and posture as the node from the same
#: options: a calibrated ``[mount]`` in ``config`` is broadcast too) and the driver's own.
DEFAULTS: dict[str, Any] = {
    **robot_defaults(),
    "torso_frame": TORSO_FRAME,
    "command_topic": ROS2_COMMAND_TOPIC,
    "joint_states_topic": "/joint_states",
    "rate": 1000.0,
    "tf_rate": 100.0,
    "command_timeout": 0.2,
    "joints_log": "",  # a JSON file: the joints at every tick (time.monotonic s, rad)
}


def controller_node(command_topic: str, joint_names: Sequence[str]) -> Any:
    """The forward velocity controller's node as ros2_control would run it (``/NAME`` for
    ``/NAME/commands``), holding the parameters a ``ForwardCommandController`` has —
    ``joints`` (the URDF's, in order) and ``interface_name`` ("velocity") — so the compensation
    node can check them; None for a topic no controller would have."""
    import rclpy
    from rclpy.parameter import Parameter

    from sracomp.ros2.rclio import controller_node_of

    target = controller_node_of(command_topic)
    if target is None:
        return None
    namespace, _, name = target.rpartition("/")
    return rclpy.create_node(name, namespace=namespace or "/", parameter_overrides=[
        Parameter("joints", Parameter.Type.STRING_ARRAY, list(joint_names)),
        Parameter("interface_name", Parameter.Type.STRING, "velocity"),
    ], automatically_declare_parameters_from_overrides=True)  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """Run the simulated driver until a stop signal."""
    from sracomp.errors import SracompError
    from sracomp.ros2.rclio import (
        BackgroundSpin,
        give_up,
        plain_node,
        start_program,
    )

    try:
        node, args, stop = start_program("sracomp ros2 driver", __doc__, DEFAULTS, argv,
                                         plain_node("sracomp_sim_driver"))  # fmt: skip
    except SracompError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from std_msgs.msg import Float64MultiArray

    try:
        setup = driver_setup(args, node.get_logger().info)
    except SracompError as exc:
        return give_up(node, "sracomp driver", exc)
    arm, mount, q = setup.arm, setup.mount, setup.q0.copy()
    joints = SimulatedJoints(arm, q, float(args.command_timeout), time.monotonic,
                             log=bool(args.joints_log))  # fmt: skip

    def on_command(msg: Any) -> None:
        if not joints.offer(msg.data):
            node.get_logger().warn(f"ignoring a command of {len(msg.data)} values "
                                   f"(or not finite)", throttle_duration_sec=5.0)  # fmt: skip

    node.create_subscription(Float64MultiArray, args.command_topic, on_command, 10)
    static_pub = _publish_mount(node, args.torso_frame, arm.base_frame, mount)  # kept: latched
    node.get_logger().info(
        f"sracomp driver: simulated {arm.name} ({arm.n} joints) on "
        f"{args.command_topic}, /joint_states at {float(args.rate):g} Hz"
    )
    controller = controller_node(args.command_topic, arm.joint_names)
    spin = BackgroundSpin(node, *([controller] if controller is not None else []))
    try:
        _drive(node, args, arm, joints, stop)
    finally:
        spin.close()
        del static_pub
        log = joints.log
        if log is not None and (failed := write_joints_log(args.joints_log, arm.joint_names,
                                                            log)):  # fmt: skip
            print(f"sracomp driver: {failed}", file=sys.stderr)
    return 0


def _publish_mount(node: Any, torso_frame: str, base_frame: str, mount: Any) -> Any:
    """The mount (torso → the arm's base) once on ``/tf_static`` (latched: the publisher,
    returned, must live as long as the driver)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from tf2_msgs.msg import TFMessage

    from sracomp.ros2.rclio import transform_msg
    from sracomp.spatial import matrix_to_quat

    static_qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    static_pub = node.create_publisher(TFMessage, "/tf_static", static_qos)
    stamp = node.get_clock().now().to_msg()
    link = transform_msg(torso_frame, base_frame, stamp, mount.p_hb, matrix_to_quat(mount.r_hb))
    static_pub.publish(TFMessage(transforms=[link]))
    return static_pub


def _drive(node: Any, args: Any, arm: Any, joints: SimulatedJoints, stop: list[bool]) -> None:
    """Tick at ``rate`` until a stop signal: integrate the command, publish ``/joint_states``
    and, every ``rate / tf_rate`` ticks, the EE on ``/tf``."""
    import rclpy
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage

    from sracomp.ros2.rclio import transform_msg
    from sracomp.spatial import matrix_to_quat

    js_pub = node.create_publisher(JointState, args.joint_states_topic, 10)
    tf_pub = node.create_publisher(TFMessage, "/tf", 10)
    ws = arm.workspace()
    period, tf_every = 1.0 / float(args.rate), max(1, round(float(args.rate) / float(args.tf_rate)))
    next_at = time.monotonic()
    joints.tick(next_at)
    k = 0
    while not stop[0] and rclpy.ok():
        qdot = joints.tick(time.monotonic())
        stamp = node.get_clock().now().to_msg()
        js = JointState(name=list(arm.joint_names), position=joints.q.tolist(),
                        velocity=qdot.tolist())  # fmt: skip
        js.header.stamp = stamp
        js_pub.publish(js)
        if k % tf_every == 0:
            arm.update_pose(joints.q, ws)
            ee = transform_msg(arm.base_frame, arm.ee_frame, stamp, ws.p, matrix_to_quat(ws.rot))
            tf_pub.publish(TFMessage(transforms=[ee]))
        k += 1
        next_at += period
        time.sleep(max(0.0, next_at - time.monotonic()))
        if time.monotonic() - next_at > 0.5:  # far behind (a loaded machine): catch up
            next_at = time.monotonic()

if __name__ == "__main__":
    sys.exit(main())

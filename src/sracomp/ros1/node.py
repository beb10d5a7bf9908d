"""The compensation node (ROS 1): the Xsens bridge's torso pose in, ros_control commands out.

Inputs: the torso pose from TF (``world`` → ``skeleton_t8``, both names parameters) or from
``/xsens/link_states``; the arm's joints from ``/joint_states``. Output: joint velocities as
``std_msgs/Float64MultiArray`` on the group velocity controller's command topic, joints in the
URDF's order. Homing when the user stands still, a watchdog (no valid torso sample for
``timeout`` → zero command at once; for ``rehome_after`` → re-home), and a status topic
(``diagnostic_msgs/DiagnosticArray`` on ``~status``). The same LiveLoop and controller as
``sracomp run``.

Run: ``sracomp ros node [options]`` or ``python -m sracomp.ros1.node``; every option can also be
set as a private ROS parameter (``_method:=ours`` on the command line, or ``<param>`` in a
launch file); an option given on the command line wins.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sracomp.app.node.build import build_node, check_source
from sracomp.app.node.controller_check import (
    CONTROLLER_CHECK_WAIT,
    check_controller_joints,
    controller_namespace,
    judge_controller,
    unaskable,
    waiting_for,
)
from sracomp.app.node.options import node_defaults
from sracomp.app.node.reports import (
    CommandRecord,
    SessionRecorder,
    diagnostic_array,
    final_report,
    status_values,
    write_steps_log,
)
from sracomp.compensation.command import JointCommand
from sracomp.io.ros_messages import (
    DEFAULT_COMMAND_TOPIC,
    LINK_STATES_TOPIC,
)

DEFAULTS: dict[str, Any] = {
    **node_defaults(LINK_STATES_TOPIC, DEFAULT_COMMAND_TOPIC),
}
SOURCES = ("tf", "link_states", "pose")


def parser() -> argparse.ArgumentParser:
    """The node's options (all also private ROS parameters of the same name)."""
    from sracomp.app.node.options import option_parser

    return option_parser("sracomp ros node", __doc__, DEFAULTS)


class CommandPublisher(CommandRecord):
    """A LiveLoop sink publishing Float64MultiArray commands; records the latency from the
    torso sample's stamp to the publish (ROS clock, s)."""

    def __init__(self, rospy: Any, topic: str) -> None:
        from std_msgs.msg import Float64MultiArray

        super().__init__(rospy.get_time)
        self.rospy = rospy
        self.msg_cls = Float64MultiArray
        self.pub = rospy.Publisher(topic, Float64MultiArray, queue_size=10, tcp_nodelay=True)

    def write(self, cmd: JointCommand) -> None:
        if self.rospy.is_shutdown():
            return
        self.pub.publish(self.msg_cls(data=[float(x) for x in cmd.qdot]))
        self.sent(cmd)

    def close(self) -> None:
        """Nothing to release (the final zero command was written by the loop)."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the node until ROS shuts down."""
    from sracomp.app.loop import LiveLoop
    from sracomp.errors import SracompError
    from sracomp.ros1.rosio import (
        JointStates,
        LinkStatesTorsoSource,
        PoseTorsoSource,
        TfTorsoSource,
        import_rospy,
        start_node,
    )

    rospy = import_rospy()
    # our own signal handling (start_node): the loop ends, sends its last zero command while
    # the publisher is still open, and only then is ROS shut down
    args, stop = start_node(rospy, "sracomp", parser(), DEFAULTS, argv)
    try:
        check_source(args.source, SOURCES)
        setup = build_node(args, rospy.loginfo)
        check_controller_joints(setup.arm.joint_names, args.controller_joints)
        if not args.controller_joints and not _check_the_controller(
            rospy, args.command_topic, setup.arm.joint_names, stop
        ):
            rospy.loginfo("sracomp: stopped before the controller answered; nothing commanded")
            return 0
    except SracompError as exc:
        rospy.logfatal(f"sracomp: {exc}")
        return 2
    arm, controller, live, q0 = setup.arm, setup.controller, setup.live, setup.q0
    clock = time.monotonic
    if args.source == "link_states":
        source = LinkStatesTorsoSource(rospy, args.link_states_topic, args.torso_frame, clock)
    elif args.source == "pose":
        source = PoseTorsoSource(rospy, args.pose_topic, clock)
    else:
        source = TfTorsoSource(rospy, args.world_frame, args.torso_frame, clock)
    # a joint state older than the input timeout is never controlled from (the loop holds)
    joints = JointStates(rospy, args.joint_states_topic, arm.joint_names, clock,
                         float(args.timeout))  # fmt: skip
    commands = CommandPublisher(rospy, args.command_topic)
    status_pub = _StatusPublisher(rospy, source, joints, commands)
    tracked = None
    if args.session_tracker_frame:
        world = args.session_tracker_world or args.world_frame
        tracked = _tf_point(rospy, world, args.session_tracker_frame)
    try:
        session = SessionRecorder(args.session, arm.joint_names, tracked) if args.session else None
    except SracompError as exc:
        rospy.logfatal(f"sracomp: {exc}")
        return 2
    loop = LiveLoop(
        source,
        controller,
        q0,
        [commands],
        live,
        clock=clock,
        joints=joints.latest,
        joints_at=joints.arrived_at,
        log_steps=bool(args.steps_log),
        on_status=status_pub.publish,
        on_message=rospy.loginfo,
        on_sample=None if session is None else session.on_sample,
    )
    rospy.loginfo(
        f"sracomp: {args.method} on {arm.name} ({arm.n} joints), torso from "
        f"{args.source} {args.world_frame}->{args.torso_frame}, commands on "
        f"{args.command_topic}"
    )
    try:
        summary = loop.run(should_stop=lambda: stop[0] or rospy.is_shutdown())
        if args.steps_log and (failed := write_steps_log(args.steps_log, summary)):
            rospy.logerr(f"sracomp: {failed}")
        rospy.loginfo(final_report(summary, commands.latencies, commands.first_command_age))
    finally:
        time.sleep(0.1)  # let the last zero command go out
        if session is not None:
            rospy.loginfo(session.close())
        rospy.signal_shutdown("sracomp node stopped")
    return 0


def _check_the_controller(rospy: Any, command_topic: str, joint_names: Sequence[str],
                          stop: list[bool]) -> bool:  # fmt: skip
    """Before any command: the ros_control controller's parameters on the parameter server
    (its ``joints`` and type) against the arm, asked until they appear (said every
    :data:`CONTROLLER_CHECK_WAIT` s) or a stop signal; a controller that would move other
    joints, through a position interface, or that does not say which, is never commanded
    (ConfigError), nor is a topic that is no controller's ``/command``. False: a stop signal
    came first (nothing was commanded)."""
    from sracomp.errors import ConfigError
    from sracomp.ros1.rosio import controller_parameters

    if controller_namespace(command_topic, "/command") is None:
        raise ConfigError(unaskable(command_topic, "/command"))
    said = time.monotonic()
    while (params := controller_parameters(rospy, command_topic)) is None:
        if stop[0] or rospy.is_shutdown():
            return False
        if time.monotonic() - said >= CONTROLLER_CHECK_WAIT:
            said = time.monotonic()
            rospy.logwarn(waiting_for(f"the joints and type of {command_topic}'s controller "
                                      "on the parameter server"))  # fmt: skip
        time.sleep(0.1)
    verdict, why = judge_controller(joint_names, params)
    if verdict is not True:
        raise ConfigError(f"{why}: not commanding it (controller_joints names the joints of a "
                          "controller that does not say)")  # fmt: skip
    rospy.loginfo(f"sracomp: {why}")
    return True


def _tf_point(rospy: Any, parent: str, child: str) -> Callable[[], np.ndarray | None]:
    """The latest position (m) of TF frame ``child`` in ``parent`` (a tracker's EE marker), or
    None while TF has none (a tf2 buffer fed by /tf)."""
    import tf2_ros

    buffer = tf2_ros.Buffer()
    listener = tf2_ros.TransformListener(buffer)

    def latest() -> np.ndarray | None:
        _ = listener  # kept alive with the closure
        try:
            tr = buffer.lookup_transform(parent, child, rospy.Time(0))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException,
                tf2_ros.ExtrapolationException):  # fmt: skip
            return None
        t = tr.transform.translation
        return np.array([t.x, t.y, t.z])

    return latest


class _StatusPublisher:
    """The loop's status as diagnostic_msgs/DiagnosticArray on ~status."""

    def __init__(self, rospy: Any, source: Any, joints: Any, commands: CommandPublisher) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        self.rospy, self.source, self.joints, self.commands = rospy, source, joints, commands
        self.classes = (DiagnosticArray, DiagnosticStatus, KeyValue)
        self.pub = rospy.Publisher("~status", DiagnosticArray, queue_size=2)

    def publish(self, info: dict[str, object]) -> None:
        values = status_values(info, self.source, self.joints, self.commands.latencies)
        msg = diagnostic_array(self.classes, info, values)
        msg.header.stamp = self.rospy.Time.now()
        self.pub.publish(msg)


if __name__ == "__main__":
    sys.exit(main())

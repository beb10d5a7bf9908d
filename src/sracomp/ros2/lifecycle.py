"""The ROS 2 compensation node's lifecycle node (see :mod:`sracomp.ros2.node`): imported only
when the node runs, since it subclasses rclpy's LifecycleNode."""

from __future__ import annotations

import math
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from sracomp.app.loop import LiveLoop
from sracomp.app.node.build import NodeSetup, build_node, check_source
from sracomp.app.node.controller_check import (
    CONTROLLER_CHECK_WAIT,
    check_controller_joints,
    judge_controller,
    unaskable,
    waiting_for,
)
from sracomp.app.node.reports import (
    CommandRecord,
    SessionRecorder,
    diagnostic_array,
    final_report,
    status_values,
    write_steps_log,
)
from sracomp.compensation.command import JointCommand
from sracomp.errors import ConfigError, SracompError
from sracomp.ros2.rclio import (
    CONTROLLER_PARAMETERS,
    JointStates,
    LinkStatesSource,
    PoseSource,
    TfSource,
    ask_parameters,
    controller_node_of,
    ros_time,
)

SOURCES = ("tf", "link_states", "pose")


class CommandPublisher(CommandRecord):
    """A LiveLoop sink publishing Float64MultiArray commands; records the latency from the
    torso sample's stamp to the publish (ROS clock, s)."""

    def __init__(self, node: Any, topic: str) -> None:
        from std_msgs.msg import Float64MultiArray

        super().__init__(lambda: ros_time(node))
        self.msg_cls = Float64MultiArray
        self.pub = node.create_publisher(Float64MultiArray, topic, 10)

    def write(self, cmd: JointCommand) -> None:
        self.pub.publish(self.msg_cls(data=[float(x) for x in cmd.qdot]))
        self.sent(cmd)

    def close(self) -> None:
        """Nothing to release (the final zero command was written by the loop)."""


class CompensationNode(LifecycleNode):  # type: ignore[misc, valid-type]
    """See the module docstring."""

    def __init__(self, args: Any, stop: list[bool]) -> None:
        super().__init__("sracomp")
        self.args = args  # its parameters are declared by start_program
        self.stop = stop  # the process's stop flag (set by a stop signal, or a failure here)
        self.setup: NodeSetup | None = None
        self.entities: list[Any] = []
        self.loop_thread: threading.Thread | None = None
        self.stop_loop = False
        self.failure: str | None = None  # why configure failed
        self.loop_failure: str | None = None  # why the loop ended on its own
        self.loop: LiveLoop | None = None
        # the forward controller's parameters: "pending" (asked), "checked", "unchecked"
        # (no answer, or nothing to check), "refused"
        self.controller_check = "unchecked"
        self.check_deadline = 0.0
        self.stop_asking: Any = None
        self.check_target = ""
        self.session: SessionRecorder | None = None
        self.torso_publishers_warned = 1  # the count a warning was last given for

    # -------------------------------------------------------------- lifecycle
    def on_configure(self, state: Any) -> Any:
        a = self.args
        self.failure = None
        try:
            check_source(a.source, SOURCES)
            if not a.controller_joints and controller_node_of(a.command_topic) is None:
                raise ConfigError(unaskable(a.command_topic, "~/commands"))
            setup = build_node(a, self.get_logger().info)
            check_controller_joints(setup.arm.joint_names, a.controller_joints)
            self.entities = []
            self.session = self.make_session(setup)  # before anything subscribes or publishes
        except SracompError as exc:
            self.get_logger().fatal(f"sracomp: {exc}")
            self.failure = str(exc)
            return TransitionCallbackReturn.FAILURE
        clock = time.monotonic
        if a.source == "link_states":
            self.source = LinkStatesSource(self, a.link_states_topic, a.torso_frame, clock)
        elif a.source == "pose":
            self.source = PoseSource(self, a.pose_topic, clock)
        else:
            self.source = TfSource(self, a.world_frame, a.torso_frame, clock)
        # a joint state older than the input timeout is never controlled from
        self.joints = JointStates(self, a.joint_states_topic, setup.arm.joint_names, clock,
                                  float(a.timeout))  # fmt: skip
        self.commands = CommandPublisher(self, a.command_topic)
        self.status_pub = self.create_publisher(DiagnosticArray, "~/status", 2)
        self.entities += [*self.source.subs, *self.joints.subs, self.commands.pub,
                          self.status_pub]  # fmt: skip
        self.setup = setup
        target = controller_node_of(a.command_topic)
        if a.controller_joints:
            self.controller_check = "checked"
        else:  # ask the controller itself until it answers; hold the arm meanwhile
            self.controller_check = "pending"
            self.check_target = target
            self.check_deadline = time.monotonic() + CONTROLLER_CHECK_WAIT
            self.stop_asking = ask_parameters(self, target, CONTROLLER_PARAMETERS,
                                              self.on_controller_parameters)  # fmt: skip
        self.get_logger().info(
            f"sracomp: configured {a.method} on {setup.arm.name} ({setup.arm.n} joints), "
            f"torso from {a.source}, commands on {a.command_topic}"
        )
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: Any) -> Any:
        if self.setup is None:  # the state machine allows this only after configure
            return TransitionCallbackReturn.FAILURE
        s = self.setup
        self.stop_loop = False
        self.loop = LiveLoop(
            self.source,
            s.controller,
            s.q0,
            [self.commands],
            s.live,
            clock=time.monotonic,
            joints=self.checked_joints,
            joints_at=self.joints.arrived_at,
            on_status=self.publish_status,
            on_message=lambda text: self.get_logger().info(text),
            log_steps=bool(self.args.steps_log),
            on_sample=None if self.session is None else self.session.on_sample,
        )
        self.loop_thread = threading.Thread(target=self._run_loop, name="sracomp-loop",
                                            daemon=True)  # fmt: skip
        self.loop_thread.start()
        self.get_logger().info("sracomp: active, waiting for the wearer to stand still")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: Any) -> Any:
        self.halt()
        self.get_logger().info("sracomp: inactive (zero command sent)")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: Any) -> Any:
        self.release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: Any) -> Any:
        self.halt()
        self.release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: Any) -> Any:
        self.halt()
        self.release()
        return TransitionCallbackReturn.SUCCESS

    # ----------------------------------------------------------------- loop
    def _run_loop(self) -> None:
        assert self.loop is not None
        try:
            summary = self.loop.run(should_stop=lambda: self.stop_loop or self.stop[0])
            if self.args.steps_log and (failed := write_steps_log(self.args.steps_log,
                                                                  summary)):  # fmt: skip
                self.get_logger().error(f"sracomp: {failed}")
            self.get_logger().info(
                final_report(summary, self.commands.latencies, self.commands.first_command_age)
            )
        except Exception as exc:  # the loop sent its zero; the process must end
            self.loop_failure = f"{type(exc).__name__}: {exc}"
            self.get_logger().fatal(f"sracomp: the loop stopped: {self.loop_failure}")
            self.stop[0] = True

    # ------------------------------------------------- the controller's joints
    def on_controller_parameters(self, params: dict[str, Any]) -> None:
        """The forward controller answered (executor thread)."""
        if self.setup is None or self.controller_check != "pending":
            return
        verdict, why = judge_controller(self.setup.arm.joint_names, params)
        if verdict is not True:  # other joints, a position interface, or nothing to check
            self.controller_check = "refused"
            self.loop_failure = why
            self.get_logger().fatal(
                f"sracomp: {why}: not commanding it (controller_joints names the joints of a "
                "controller that does not say)"
            )
            self.stop[0] = True
        else:
            self.controller_check = "checked"
            self.get_logger().info(f"sracomp: {why}")

    def checked_joints(self) -> Any:
        """The measured joints for the loop — none (the arm held) while the controller's
        parameters are awaited, or after they were refused."""
        if self.controller_check == "pending":
            now = time.monotonic()
            if now >= self.check_deadline:  # said every few seconds, asked until it answers
                self.check_deadline = now + CONTROLLER_CHECK_WAIT
                self.get_logger().warn(waiting_for(f"the joints of {self.check_target} (its "
                                                   "parameters)"))  # fmt: skip
            return None
        if self.controller_check == "refused":
            return None
        return self.joints.latest()

    def make_session(self, setup: NodeSetup) -> SessionRecorder | None:
        """The calibration session of ``session`` (with the EE marker of
        ``session_tracker_frame`` on TF, in ``session_tracker_world``), or None. The file is
        checked before the marker's subscriptions are made."""
        a = self.args
        if not a.session:
            return None
        markers: list[TfSource] = []

        def tracked() -> Any:
            found = markers[0].tree.lookup(markers[0].world, markers[0].torso)
            return None if found is None else found[1]

        recorder = SessionRecorder(a.session, setup.arm.joint_names,
                                   tracked if a.session_tracker_frame else None)  # fmt: skip
        if a.session_tracker_frame:
            world = a.session_tracker_world or a.world_frame
            markers.append(TfSource(self, world, a.session_tracker_frame, time.monotonic))
            # the marker's chain joins the bridge's TF and the tracker's, stamped by different
            # clocks: its newest pose from each link's newest transform, as tf2's latest is
            markers[0].tree.tolerance = math.inf
            self.entities += markers[0].subs
        return recorder

    def halt(self) -> None:
        """Stop the loop (its last command is a zero) and wait for it; finish the calibration
        session (a later activation records none until the node is configured again)."""
        self.stop_loop = True
        if self.loop_thread is not None:
            self.loop_thread.join(timeout=5.0)
            self.loop_thread = None
        self.close_session()

    def close_session(self) -> None:
        if self.session is not None:
            self.get_logger().info(self.session.close())
            self.session = None

    def release(self) -> None:
        self.close_session()
        for entity in self.entities:
            if hasattr(entity, "publish"):
                self.destroy_publisher(entity)
            else:
                self.destroy_subscription(entity)
        self.entities = []
        self.setup = None

    def torso_publishers(self) -> int:
        """How many publishers the torso topic has (link states or pose: DDS knows each; TF
        has many by design, so 0 there), warned of once each time it grows past one — a
        second publisher is a second source of the arm's motion (only the wearer's suit may
        move it)."""
        a = self.args
        topic = {"link_states": a.link_states_topic, "pose": a.pose_topic}.get(a.source)
        if topic is None:
            return 0
        count = self.count_publishers(topic)
        if count > 1 and count > self.torso_publishers_warned:
            self.torso_publishers_warned = count
            self.get_logger().warn(
                f"sracomp: {count} publishers on the torso topic {topic}: only the wearer's "
                "suit should publish it (another one moves the arm)"
            )
        return count

    def publish_status(self, info: dict[str, object]) -> None:
        values = status_values(info, self.source, self.joints, self.commands.latencies)
        values["torso_publishers"] = self.torso_publishers()
        msg = diagnostic_array((DiagnosticArray, DiagnosticStatus, KeyValue), info, values)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)

"""The compensation node (ROS 2 Jazzy): Xsens' ROS 2 bridge in, ros2_control commands out.

A lifecycle node, as the bridge's are. ``configure`` loads the arm, its posture and the
controller (kernels warm) and creates the subscriptions and publishers; ``activate`` starts the
live loop (the same LiveLoop and controller as ``sracomp run`` and the ROS 1 node: homing when
the wearer stands still, then compensation); ``deactivate`` stops it — its last command is a
zero — and ``cleanup`` releases everything. With ``autostart`` (the default) the node configures
and activates itself; ``--no-autostart`` leaves the transitions to a lifecycle manager
(``ros2 lifecycle set /sracomp configure``).

In: the torso from TF (``source:=tf``: the bridge's tree ``world`` → … → ``skeleton_t8``, or a
direct transform), from the bridge's ``xsens_mvn_msgs/LinkStateArray`` (``source:=link_states``:
pose and twist, the suit's velocity channel), or from a ``geometry_msgs/PoseStamped`` topic
(``source:=pose``); the joints from ``/joint_states``. Out: ``std_msgs/Float64MultiArray`` on the
forward velocity controller's ``/forward_velocity_controller/commands``, joints in the URDF's
order (checked against ``controller_joints`` when given: the controller's ``joints`` parameter);
``diagnostic_msgs/DiagnosticArray`` on ``~/status`` (state, rate, latency, rejected samples).
``steps_log``: a JSON file written when the loop stops — each running step's time
(``time.monotonic``, s) and torso sample, and the EE position held — which, with the simulated
driver's ``joints_log``, scores the arm from the driver's own joints (benchmarks/ros_live.py).

Every stop path sends a zero command: deactivate, shutdown, SIGINT/TERM/HUP and the other
signals of :data:`~sracomp.app.stopping.STOP_SIGNALS`, a failure in the loop; no valid torso
sample for ``timeout`` (0.1 s) holds the arm at once.

Run: ``sracomp ros2 node [options] [--ros-args -p name:=value --params-file FILE.yaml]``; every
option is also a ROS 2 parameter of the same name; an option given on the command line wins.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

from sracomp.app.nodecore import (
    NODE_DEFAULTS,
    NodeSetup,
    answers_a_sample,
    build_node,
    final_report,
    process_age,
    status_values,
    write_steps_log,
)
from sracomp.app.states import LoopState
from sracomp.compensation.command import JointCommand
from sracomp.io.ros_messages import (
    ROS2_COMMAND_TOPIC,
    ROS2_LINK_STATES_TOPIC,
    TORSO_FRAME,
    WORLD_FRAME,
)

DEFAULTS: dict[str, Any] = {
    **NODE_DEFAULTS,
    "source": "tf",
    "world_frame": WORLD_FRAME,
    "torso_frame": TORSO_FRAME,
    "link_states_topic": ROS2_LINK_STATES_TOPIC,
    "pose_topic": "/torso_pose",
    "joint_states_topic": "/joint_states",
    "command_topic": ROS2_COMMAND_TOPIC,
    "controller_joints": "",  # comma-separated: the forward controller's joints, to check
    "autostart": True,
}
SOURCES = ("tf", "link_states", "pose")


def parser() -> Any:
    """The node's options (all also ROS 2 parameters of the same name)."""
    from sracomp.app.nodecore import option_parser

    return option_parser("sracomp ros2 node", __doc__, DEFAULTS)


class CommandPublisher:
    """A LiveLoop sink publishing Float64MultiArray commands; measures the latency from the
    torso sample's stamp to the publish (ROS clock, s)."""

    def __init__(self, node: Any, topic: str) -> None:
        from std_msgs.msg import Float64MultiArray

        from sracomp.ros2.rclio import ros_time

        self.node, self.msg_cls, self.now = node, Float64MultiArray, lambda: ros_time(node)
        self.pub = node.create_publisher(Float64MultiArray, topic, 10)
        self.latencies: list[float] = []
        self.last: JointCommand | None = None
        self.first_command_age: float | None = None  # s after the process started

    def write(self, cmd: JointCommand) -> None:
        self.pub.publish(self.msg_cls(data=[float(x) for x in cmd.qdot]))
        self.last = cmd
        if self.first_command_age is None:
            self.first_command_age = process_age()
        if answers_a_sample(cmd):
            self.latencies.append(self.now() - cmd.t)

    def close(self) -> None:
        """Nothing to release (the final zero command was written by the loop)."""


#: How long the node waits for the forward controller's parameters before it says they are
#: not checked and goes on (s); until then the loop holds the arm (no joint state for it).
CONTROLLER_CHECK_WAIT = 2.0


def judge_controller(joint_names: Sequence[str], params: dict[str, Any]) -> tuple[bool | None, str]:
    """The forward controller's parameters (``joints``, ``interface_name``: None where it has
    none) against the arm: (True, why) when they match, (False, why) when commanding it would
    move the wrong joints or through a position interface, (None, why) when it does not say."""
    joints, interface = params.get("joints"), params.get("interface_name")
    if interface not in (None, "", "velocity"):
        return False, (f"the controller's interface_name is {interface!r}: it would take the "
                       "joint velocities as positions")  # fmt: skip
    if not joints:
        return None, "the controller has no joints parameter: the joint order is not checked"
    if list(joints) != list(joint_names):
        return False, (f"the controller's joints {list(joints)} differ from the URDF's "
                       f"{list(joint_names)} (order matters: the command is in the URDF's "
                       "order)")  # fmt: skip
    return True, f"the controller's joints match the URDF's ({', '.join(joints)})"


def check_controller_joints(setup: NodeSetup, listed: str) -> None:
    """The forward controller's joints as given (``controller_joints``, comma-separated) must
    be the URDF's, in its order (:func:`judge_controller`): the command's i-th value drives the
    controller's i-th joint."""
    from sracomp.errors import ConfigError

    if not listed:
        return
    names = [n.strip() for n in listed.split(",") if n.strip()]
    verdict, why = judge_controller(setup.arm.joint_names, {"joints": names})
    if verdict is not True:
        raise ConfigError(f"controller_joints {listed!r}: {why}")


def make_node(args: Any, stop: list[bool]) -> Any:
    """The lifecycle node (its class is built here: rclpy is imported only when running)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

    from sracomp.app.loop import LiveLoop
    from sracomp.errors import ConfigError, SracompError
    from sracomp.ros2.rclio import (
        CONTROLLER_PARAMETERS,
        JointStates,
        LinkStatesSource,
        PoseSource,
        TfSource,
        ask_parameters,
        controller_node_of,
    )

    class CompensationNode(LifecycleNode):  # type: ignore[misc, valid-type]
        """See the module docstring."""

        def __init__(self) -> None:
            super().__init__("sracomp")
            self.args = args  # its parameters are declared by start_program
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

        # -------------------------------------------------------------- lifecycle
        def on_configure(self, state: Any) -> Any:
            a = self.args
            self.failure = None
            try:
                if a.source not in SOURCES:
                    raise ConfigError(f"source must be one of {', '.join(SOURCES)}, "
                                      f"not {a.source!r}")  # fmt: skip
                setup = build_node(a, self.get_logger().info)
                check_controller_joints(setup, a.controller_joints)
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
            self.entities = [*self.source.subs, *self.joints.subs, self.commands.pub,
                             self.status_pub]  # fmt: skip
            self.setup = setup
            target = controller_node_of(a.command_topic)
            if a.controller_joints:
                self.controller_check = "checked"
            elif target is not None:  # ask the controller itself; hold the arm meanwhile
                self.controller_check = "pending"
                self.check_deadline = time.monotonic() + CONTROLLER_CHECK_WAIT
                self.stop_asking = ask_parameters(self, target, CONTROLLER_PARAMETERS,
                                                  self.on_controller_parameters)  # fmt: skip
            else:
                self.controller_check = "unchecked"
                self.warn_unchecked(f"{a.command_topic} is not a controller's ~/commands")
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
                summary = self.loop.run(should_stop=lambda: self.stop_loop or stop[0])
                if self.args.steps_log and (failed := write_steps_log(self.args.steps_log,
                                                                      summary)):  # fmt: skip
                    self.get_logger().error(f"sracomp: {failed}")
                self.get_logger().info(
                    final_report(summary, self.commands.latencies, self.commands.first_command_age)
                )
            except Exception as exc:  # the loop sent its zero; the process must end
                self.loop_failure = f"{type(exc).__name__}: {exc}"
                self.get_logger().fatal(f"sracomp: the loop stopped: {self.loop_failure}")
                stop[0] = True

        # ------------------------------------------------- the controller's joints
        def warn_unchecked(self, why: str) -> None:
            assert self.setup is not None
            self.get_logger().warn(
                f"sracomp: {why}, so the command's joint order (the URDF's: "
                f"{', '.join(self.setup.arm.joint_names)}) is not checked against the "
                "controller's (set controller_joints to check it)"
            )

        def on_controller_parameters(self, params: dict[str, Any]) -> None:
            """The forward controller answered (executor thread)."""
            if self.setup is None or self.controller_check != "pending":
                return
            verdict, why = judge_controller(self.setup.arm.joint_names, params)
            if verdict is False:
                self.controller_check = "refused"
                self.loop_failure = why
                self.get_logger().fatal(f"sracomp: {why}: not commanding it")
                stop[0] = True
            elif verdict is None:
                self.controller_check = "unchecked"
                self.warn_unchecked(why)
            else:
                self.controller_check = "checked"
                self.get_logger().info(f"sracomp: {why}")

        def checked_joints(self) -> Any:
            """The measured joints for the loop — none (the arm held) while the controller's
            parameters are awaited, or after they were refused."""
            if self.controller_check == "pending":
                if time.monotonic() < self.check_deadline:
                    return None
                self.controller_check = "unchecked"
                if self.stop_asking is not None:
                    self.stop_asking()
                self.warn_unchecked(f"the controller gave no parameters within "
                                    f"{CONTROLLER_CHECK_WAIT:g} s")  # fmt: skip
            if self.controller_check == "refused":
                return None
            return self.joints.latest()

        def halt(self) -> None:
            """Stop the loop (its last command is a zero) and wait for it."""
            self.stop_loop = True
            if self.loop_thread is not None:
                self.loop_thread.join(timeout=5.0)
                self.loop_thread = None

        def release(self) -> None:
            for entity in self.entities:
                if hasattr(entity, "publish"):
                    self.destroy_publisher(entity)
                else:
                    self.destroy_subscription(entity)
            self.entities = []
            self.setup = None

        def publish_status(self, info: dict[str, object]) -> None:
            values = status_values(info, self.source, self.joints, self.commands.latencies)
            state = str(info["state"])
            st = DiagnosticStatus(
                level=DiagnosticStatus.OK if state == LoopState.RUNNING else DiagnosticStatus.WARN,
                name="sracomp compensation",
                message=state,
                hardware_id="sracomp",
                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
            )
            msg = DiagnosticArray(status=[st])
            msg.header.stamp = self.get_clock().now().to_msg()
            self.status_pub.publish(msg)

    return CompensationNode()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the node until a stop signal or a failure; 0 after a clean stop."""
    from sracomp.errors import SracompError
    from sracomp.ros2.rclio import make_executor, spin_until, start_program

    # the loop thread must get the interpreter soon after a sample arrives, while the executor
    # thread handles the bridge's TF flood: hand it over every 0.5 ms instead of 5 ms
    sys.setswitchinterval(5e-4)
    try:
        node, args, stop = start_program("sracomp ros2 node", __doc__, DEFAULTS, argv, make_node)
    except SracompError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    import rclpy

    code = 0
    try:
        executor = make_executor()
        executor.add_node(node)
        if args.autostart:
            node.trigger_configure()
            if node.failure is not None:
                code = 2
                return code
            node.trigger_activate()
        spin_until(executor, lambda: stop[0])
        code = 1 if node.loop_failure is not None else 0
        if node.controller_check == "refused":
            code = 2  # a configuration error: the controller is not the one to command
    except SracompError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    finally:
        node.halt()  # the zero command, while the publisher is still open
        time.sleep(0.1)  # let it go out
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())

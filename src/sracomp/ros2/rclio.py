"""rclpy pieces shared by the ROS 2 nodes: parameters, torso sources, joint states, messages.

Imported only where rclpy exists (the ROS 2 Jazzy wheels from PyPI in ``.venv-ros2``, or a system
ROS 2 install); tf2_msgs and xsens_mvn_msgs come from ``ros2/msgs`` (built by the Makefile) or
from the lab's own ROS 2 install (docs/ros.md).

Stamps: ``builtin_interfaces/Time`` (sec, nanosec) → s. Quaternions: ROS orders them x, y, z, w;
everything handed to sracomp is w, x, y, z.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sracomp.app.node.controller_check import controller_namespace
from sracomp.app.node.options import option_parser
from sracomp.app.node.sources import JointStateBuffer, LinkStatesTorso, PoseTorso, TfTorso
from sracomp.errors import ConfigError, SracompError
from sracomp.spatial import FloatArray

#: The environment that keeps DDS on this machine: discovery on localhost only, and a Fast DDS
#: profile whose only transport is UDP on 127.0.0.1 (no multicast on other interfaces).
PROFILE = os.path.join(os.path.dirname(__file__), "fastdds_loopback.xml")


def loopback_env(env: dict[str, str] | None = None) -> dict[str, str]:
    """``env`` (default: this process's) with DDS kept on the loopback interface."""
    out = dict(os.environ if env is None else env)
    out["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    out["FASTRTPS_DEFAULT_PROFILES_FILE"] = PROFILE
    out["FASTDDS_DEFAULT_PROFILES_FILE"] = PROFILE
    out.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return out


def import_rclpy() -> Any:
    """rclpy (with the message packages the nodes need), or a one-line error saying how."""
    try:
        import rclpy
        import tf2_msgs.msg  # noqa: F401 - built from ros2/msgs or the lab's ROS 2
        import xsens_mvn_msgs.msg  # noqa: F401
    except ImportError as exc:
        raise SracompError(
            f"the ROS 2 nodes need rclpy, tf2_msgs and xsens_mvn_msgs ({exc.name} is missing): "
            "`make .venv-ros2/.installed` installs ROS 2 Jazzy from PyPI and builds the two "
            "message packages, then run .venv-ros2/bin/python -m sracomp ros2 ...; or use a "
            "ROS 2 Jazzy install that has them (docs/ros.md)"
        ) from None
    return rclpy


def ros_time(node: Any) -> float:
    """The node's ROS clock now (s)."""
    return float(node.get_clock().now().nanoseconds) * 1e-9


def stamp_msg(seconds: float) -> Any:
    """builtin_interfaces/Time of ``seconds``."""
    from builtin_interfaces.msg import Time

    sec = math.floor(seconds)
    return Time(sec=int(sec), nanosec=min(999_999_999, round((seconds - sec) * 1e9)))


def _vec(v: Any) -> FloatArray:
    return np.array([v.x, v.y, v.z])


def _quat(r: Any) -> FloatArray:
    return np.array([r.w, r.x, r.y, r.z])


def set_vec(v: Any, x: Sequence[float]) -> None:
    """Fill a Vector3/Point from three floats."""
    v.x, v.y, v.z = (float(c) for c in x)


def set_quat(r: Any, q: Sequence[float]) -> None:
    """Fill a geometry_msgs/Quaternion from w, x, y, z."""
    r.w, r.x, r.y, r.z = (float(c) for c in q)


# ------------------------------------------------------------------------------ parameters


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """sracomp's options and the ``--ros-args …`` part (``-p name:=value``, ``--params-file``,
    remappings), which rclpy reads."""
    argv = list(argv)
    if "--ros-args" not in argv:
        return argv, []
    i = argv.index("--ros-args")
    return argv[:i], argv[i:]


def declare_parameters(node: Any, args: argparse.Namespace, defaults: dict[str, Any]) -> None:
    """Declare every option as a ROS 2 parameter (default: the built-in one) and fill each
    option not given on the command line from it (``-p``, ``--params-file`` YAML, or the
    default). A parameter of the wrong type is a ConfigError naming it."""
    from rclpy.exceptions import InvalidParameterTypeException, ParameterException

    for name, default in defaults.items():
        try:
            value = node.declare_parameter(name, default).value
        except (InvalidParameterTypeException, ParameterException, TypeError) as exc:
            kind = type(default).__name__
            raise ConfigError(f"parameter {name} must be a {kind}: {exc}") from None
        if getattr(args, name) is None:
            setattr(args, name, value)


def plain_node(name: str) -> Callable[[argparse.Namespace, list[bool]], Any]:
    """A maker of an rclpy node called ``name`` (for :func:`start_program`)."""

    def make(args: argparse.Namespace, stop: list[bool]) -> Any:
        import rclpy

        return rclpy.create_node(name)

    return make


def start_program(
    prog: str,
    doc: str | None,
    defaults: dict[str, Any],
    argv: Sequence[str] | None,
    make_node: Callable[[argparse.Namespace, list[bool]], Any],
) -> tuple[Any, argparse.Namespace, list[bool]]:
    """How every ROS 2 program of sracomp starts: rclpy imported (a one-line error naming what
    is missing), its own options parsed and the ``--ros-args …`` part handed to rclpy, rclpy's
    signal handlers replaced by ours (every stop signal sets the returned flag: the program
    ends its loop and sends its zero before ROS shuts down), the node made by
    ``make_node(args, stop)`` and its parameters declared (:func:`declare_parameters`).
    Returns (node, options, stop flag). Raises SracompError, after shutting rclpy down."""
    from sracomp.app.stopping import stop_on_signals

    own, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = option_parser(prog, doc, defaults).parse_args(own)  # --help works without rclpy
    rclpy = import_rclpy()
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=[prog.replace(" ", "_"), *ros_args],
               signal_handler_options=SignalHandlerOptions.NO)  # fmt: skip
    stop = stop_on_signals()
    node = None
    try:
        node = make_node(args, stop)
        declare_parameters(node, args, defaults)
    except SracompError:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        raise
    return node, args, stop


def give_up(node: Any, what: str, exc: BaseException) -> int:
    """Log ``what: exc`` as fatal, destroy the node, shut rclpy down; exit status 2."""
    import rclpy

    node.get_logger().fatal(f"{what}: {exc}")
    node.destroy_node()
    rclpy.try_shutdown()
    return 2


# ----------------------------------------------------------------------------- torso sources


class TfSource(TfTorso):
    """The torso from ``/tf`` and ``/tf_static`` (the bridge's tree, or a direct transform),
    read from the serialized messages (:mod:`sracomp.ros2.cdr`: only the torso chain's
    transforms are unpacked). A message that does not parse is counted (``malformed``)."""

    def __init__(self, node: Any, world: str, torso: str, clock: Callable[[], float]) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from tf2_msgs.msg import TFMessage

        super().__init__(world, torso, clock, ros_now=lambda: ros_time(node))
        self.malformed = 0
        static_qos = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                reliability=ReliabilityPolicy.RELIABLE)  # fmt: skip
        on_static = lambda data: self._on_raw(data, True)  # noqa: E731
        self.subs = [
            node.create_subscription(TFMessage, "/tf", self._on_raw, 100, raw=True),
            node.create_subscription(TFMessage, "/tf_static", on_static, static_qos, raw=True),
        ]

    def _on_raw(self, data: bytes, static: bool = False) -> None:
        from sracomp.ros2.cdr import CdrError, tf_links

        try:
            links = tf_links(data, self.wanted())
        except CdrError:
            self.malformed += 1
            return
        self.on_links(links, static)


class LinkStatesSource(LinkStatesTorso):
    """The torso from the bridge's ``xsens_mvn_msgs/LinkStateArray`` (see
    :class:`~sracomp.app.node.sources.LinkStatesTorso`: pose and twist)."""

    def __init__(self, node: Any, topic: str, torso: str, clock: Callable[[], float]) -> None:
        from xsens_mvn_msgs.msg import LinkStateArray

        super().__init__(torso, clock, ros_now=lambda: ros_time(node))
        self.subs = [node.create_subscription(
            LinkStateArray, topic, lambda m: self.on_states(m.states), 50)]  # fmt: skip


class PoseSource(PoseTorso):
    """The torso from a ``geometry_msgs/PoseStamped`` topic (see
    :class:`~sracomp.app.node.sources.PoseTorso`)."""

    def __init__(self, node: Any, topic: str, clock: Callable[[], float]) -> None:
        from geometry_msgs.msg import PoseStamped

        super().__init__(clock, ros_now=lambda: ros_time(node))
        self.subs = [node.create_subscription(PoseStamped, topic, self.on_pose, 50)]


class JointStates(JointStateBuffer):
    """The newest ``sensor_msgs/JointState`` on ``topic``, in the arm's joint order.

    A driver may publish at 1 kHz while the loop reads at the torso's rate: each message is
    kept as its serialized bytes and only the newest is decoded, when the loop asks
    (:meth:`latest`); its age is counted from its arrival."""

    def __init__(
        self,
        node: Any,
        topic: str,
        joint_names: Sequence[str],
        clock: Callable[[], float],
        max_age: float | None,
    ) -> None:
        import threading

        from sensor_msgs.msg import JointState

        super().__init__(joint_names, clock, max_age)
        self._raw: tuple[bytes, float] | None = None
        self._raw_lock = threading.Lock()
        self._cls = JointState
        self.subs = [node.create_subscription(JointState, topic, self._on_raw, 10, raw=True)]

    def _on_raw(self, data: bytes) -> None:
        with self._raw_lock:
            self._raw = (data, self.clock())

    def latest(self) -> FloatArray | None:
        """Decode the newest state (if a new one came), then as JointStateBuffer.latest."""
        from rclpy.serialization import deserialize_message

        with self._raw_lock:
            raw, self._raw = self._raw, None
        if raw is not None:
            msg = deserialize_message(raw[0], self._cls)
            self.offer(msg.name, msg.position, at=raw[1])
        return super().latest()


def transform_msg(parent: str, child: str, stamp: Any, p: FloatArray, q: FloatArray) -> Any:
    """geometry_msgs/TransformStamped of a pose (m; quaternion w, x, y, z); ``stamp`` None
    leaves it zero, to be set when sent."""
    from geometry_msgs.msg import TransformStamped

    msg = TransformStamped()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    set_vec(msg.transform.translation, p)
    set_quat(msg.transform.rotation, q)
    return msg


def make_executor() -> Any:
    """rclpy's EventsExecutor (C++, rclpy.experimental): a callback costs a fraction of what
    the Python SingleThreadedExecutor spends on it, which matters at the bridge's 2 300 TF
    messages per second plus a 1 kHz /joint_states. The Python executor where it is missing."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # an rclpy before Jazzy's 7.1
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    return EventsExecutor()


def spin_until(executor: Any, done: Callable[[], bool], step: float = 0.05) -> None:
    """Run ``executor``'s callbacks until ``done()``, checked every ``step`` s. Each step is one
    ``spin_until_future_complete`` on a future that never completes: the callbacks of a step
    run without returning to Python between them (with the EventsExecutor, half the CPU of
    one ``spin_once`` per callback, measured here, and no backlog at the bridge's rates)."""
    from rclpy.task import Future

    never = Future()
    while not done():
        executor.spin_until_future_complete(never, timeout_sec=step)


class BackgroundSpin:
    """Spin ``node``'s callbacks on a thread of their own while the caller's loop runs;
    :meth:`close` ends the thread, destroys the node and shuts rclpy down, in that order (no
    callback runs on a destroyed node). The thread spins in short steps and checks a flag
    between them (:func:`spin_until`): the EventsExecutor's own ``shutdown`` while ``spin``
    runs hangs (rclpy 7.1.6, seen here), a flag does not."""

    def __init__(self, node: Any, *more: Any) -> None:
        import threading

        self.node, self.more = node, more
        self.executor = make_executor()
        for n in (node, *more):
            self.executor.add_node(n)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, name="rclpy-spin", daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        spin_until(self.executor, lambda: self._stop)

    def close(self) -> None:
        import rclpy

        self._stop = True
        self.thread.join(timeout=5.0)
        for n in (*self.more, self.node):
            n.destroy_node()
        rclpy.try_shutdown()


def controller_node_of(command_topic: str) -> str | None:
    """The ros2_control controller a command topic belongs to: ``/NAME/commands`` → ``/NAME``
    (a ``ForwardCommandController`` subscribes to ``~/commands``); None for another topic."""
    return controller_namespace(command_topic, "/commands")


#: What sracomp reads of a forward command controller's parameters (ros2_control's
#: ``forward_command_controller``: ``joints``, a string array; ``interface_name``, a string).
CONTROLLER_PARAMETERS = ("joints", "interface_name")


#: A node's parameter request unanswered this long (s) is sent again.
PARAMETERS_RETRY = 1.0


def ask_parameters(
    node: Any, target: str, names: Sequence[str], reply: Callable[[dict[str, Any]], None]
) -> Callable[[], None]:
    """Ask node ``target`` (its full name, e.g. ``/forward_velocity_controller``) for the
    parameters ``names`` through its ``~/get_parameters`` service, without waiting: ``reply``
    gets {name: value} (a parameter it does not have: None) from the executor once it answers;
    the request goes out as soon as discovery finds the service, and again every
    :data:`PARAMETERS_RETRY` s until an answer comes (a lost response — rclpy's "failed to send
    response (timeout)" on a loaded machine — left a node waiting for good). Returns
    ``forget()``, which stops asking (to give up waiting)."""
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters

    client = node.create_client(GetParameters, f"{target.rstrip('/')}/get_parameters")
    kinds = {
        ParameterType.PARAMETER_STRING: "string_value",
        ParameterType.PARAMETER_STRING_ARRAY: "string_array_value",
        ParameterType.PARAMETER_DOUBLE: "double_value",
        ParameterType.PARAMETER_INTEGER: "integer_value",
        ParameterType.PARAMETER_BOOL: "bool_value",
    }

    asked = [-math.inf, False]  # when the last request went out; answered

    def done(future: Any) -> None:
        if asked[1]:  # an earlier request's answer came already
            return
        asked[1] = True
        timer.cancel()
        values = getattr(future.result(), "values", None) or []
        out: dict[str, Any] = dict.fromkeys(names)
        for name, v in zip(names, values, strict=False):
            field = kinds.get(v.type)
            if field is not None:
                value = getattr(v, field)
                out[name] = list(value) if field == "string_array_value" else value
        reply(out)

    def ask() -> None:  # once the service is there (discovery), and again until answered
        now = time.monotonic()
        if asked[1] or now - asked[0] < PARAMETERS_RETRY or not client.service_is_ready():
            return
        asked[0] = now
        client.call_async(GetParameters.Request(names=list(names))).add_done_callback(done)

    timer = node.create_timer(0.05, ask)

    def forget() -> None:  # the idle client stays with the node (destroying it from another
        timer.cancel()  # thread than the executor's, while it may run its callback, is unsafe)

    return forget

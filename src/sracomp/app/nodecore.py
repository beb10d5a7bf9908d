"""What the ROS 1 and ROS 2 compensation nodes share, without either middleware.

The newest torso sample handed from subscriber callbacks to the live loop (with the checks a
ROS stamp needs), the newest joint state in the arm's order, the node's controller built from
its options, and the values of its status message. ``sracomp.ros1.rosio`` (rospy) and
``sracomp.ros2.rclio`` (rclpy) subscribe; everything they receive goes through here.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sracomp.app.loop import LiveConfig
from sracomp.app.options import RobotOptions, option_help, robot_defaults
from sracomp.compensation.supervision import LoopState
from sracomp.config import field_default
from sracomp.io.tftree import TfTree
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import FloatArray

#: A torso stamp further than this (s) ahead of the receiving node's ROS clock is refused: the
#: loop never waits for a stamp from the future (one TF stamped 10⁶ s ahead would otherwise
#: make every later, true sample look old and be dropped, and the node would never re-home).
FUTURE_TOLERANCE = 0.5

#: Options every compensation node has (ROS 1: private parameters; ROS 2: parameters): the
#: robot options of ``sracomp run`` (:class:`~sracomp.app.options.RobotOptions`), the method,
#: the stream's rate and the live loop's times (their defaults :class:`LiveConfig`'s).
NODE_DEFAULTS: dict[str, Any] = {
    **robot_defaults(),
    "method": "rjm",
    "rate": 120.0,
    "still_time": field_default(LiveConfig, "still_time"),
    "timeout": field_default(LiveConfig, "timeout"),
    "rehome_after": field_default(LiveConfig, "rehome_after"),
    "steps_log": "",
}

def node_defaults(link_states_topic: str, command_topic: str) -> dict[str, Any]:
    """The options of a compensation node, ROS 1 and ROS 2 alike (:data:`NODE_DEFAULTS`, the
    torso's source and frames, the joint states' topic), with the middleware's own defaults
    of the bridge's link-state topic and the velocity controller's command topic."""
    from sracomp.io.ros_messages import TORSO_FRAME, WORLD_FRAME

    return {
        **NODE_DEFAULTS,
        "source": "tf",
        "world_frame": WORLD_FRAME,
        "torso_frame": TORSO_FRAME,
        "link_states_topic": link_states_topic,
        "pose_topic": "/torso_pose",
        "joint_states_topic": "/joint_states",
        "command_topic": command_topic,
        "controller_joints": "",
        "session": "",
        "session_tracker_frame": "",
        "session_tracker_world": "",
    }


def playback(frames: int, loop: bool, duration: float, clock: Callable[[], float],
             stopped: Callable[[], bool]) -> Iterator[int]:  # fmt: skip
    """The frame indices a player sends, ROS 1 and ROS 2 alike: 0 … ``frames`` − 1, again and
    again with ``loop``, until ``duration`` s of ``clock`` have passed (0: no limit) or
    ``stopped()``."""
    start = clock()
    k = 0
    while not stopped():
        if k >= frames:
            if not loop:
                return
            k = 0
        if duration > 0 and clock() - start >= duration:
            return
        yield k
        k += 1


#: One help line per option name of every ROS program (node, driver, player, recorder), for
#: their ``--help``; the robot options' and the live loop's come from their declarations.
OPTION_HELP: dict[str, str] = {
    **option_help(RobotOptions),
    **{k: v for k, v in option_help(LiveConfig).items() if k in NODE_DEFAULTS},
    "method": "compensation method (sracomp info describes them; not the oracle)",
    "rate": "Hz: the node's torso stream (one control period per sample), the driver's "
    "joint-state ticks, the player's messages",
    "steps_log": "a JSON file: each step's times and torso sample, the EE held (benchmarks)",
    "source": "where the torso pose comes from: tf | link_states (| pose, ROS 2)",
    "world_frame": "TF frame the torso pose is measured in",
    "torso_frame": "TF frame of the torso (T8) the arm is mounted on",
    "link_states_topic": "the MVN bridge's LinkStateArray topic",
    "pose_topic": "a geometry_msgs/PoseStamped topic of the torso (source pose)",
    "joint_states_topic": "the arm's sensor_msgs/JointState topic",
    "command_topic": "the velocity controller's Float64MultiArray command topic",
    "controller_joints": "the forward controller's joints, comma-separated (checked against "
    "the arm's; default: asked of the controller)",
    "autostart": "start compensating without waiting for the start service",
    "session": "FILE.csv: record a mount-calibration session (torso + joint states)",
    "session_tracker_frame": "TF frame of a tracked EE marker: adds ee_x, ee_y, ee_z",
    "session_tracker_world": "the tracker's world frame (default: world_frame)",
    "tf_rate": "how often the driver broadcasts the EE on TF (Hz)",
    "command_timeout": "a command older than this (s) counts as zero, as ros_control's do",
    "joints_log": "a JSON file: the driver's joints at every tick (time.monotonic s, rad)",
    "out": "the MCAP bag to write",
    "duration": "stop after this long (s; 0: until stopped, or the motion's own length)",
    "preset": "the torso motion to play (a preset name) when no recording is given",
    "recording": "a recording to play (MVNX, CSV, BVH, C3D or bag: what sracomp replay reads)",
    "mvnx": "an MVNX recording to play instead of the preset",
    "tf_shape": "tree (the bridge's segment tree) or flat (world → torso directly)",
    "link_states": "also publish the bridge's LinkStateArray",
    "loop": "play the motion again and again",
}


class NewestSample:
    """The newest torso sample from a callback thread, handed to the loop's ``poll()``.

    A sample whose stamp does not advance is dropped (``dropped``); one stamped more than
    :data:`FUTURE_TOLERANCE` ahead of ``ros_now()`` (the node's ROS clock, s) is refused
    (``future``) and does not move the newest stamp.
    """

    def __init__(self, ros_now: Callable[[], float] | None = None) -> None:
        self._cond = threading.Condition()
        self._sample: TorsoSample | None = None
        self._last_t = -math.inf
        self._ros_now = ros_now
        self.last_arrival = math.nan
        self.last_stamp = math.nan  # ROS time (s) of the newest sample
        self.pending_arrival = math.nan
        self.received = 0
        self.dropped = 0
        self.future = 0

    def offer(self, sample: TorsoSample, arrival: float) -> None:
        """Hand over one sample received at ``arrival`` (the loop's clock, s)."""
        with self._cond:
            self.received += 1
            if self._ros_now is not None and sample.t > self._ros_now() + FUTURE_TOLERANCE:
                self.future += 1
                return
            if not sample.t > self._last_t:
                self.dropped += 1
                return
            self._last_t = sample.t
            self._sample = sample
            self.last_stamp = sample.t
            self.pending_arrival = arrival
            self._cond.notify()

    def poll(self, timeout: float) -> TorsoSample | None:
        """Wait up to ``timeout`` s for a new sample (the live loop's source interface)."""
        with self._cond:
            if self._sample is None:
                self._cond.wait(timeout)
            sample, self._sample = self._sample, None
            if sample is not None:
                self.last_arrival = self.pending_arrival
            return sample


class JointStateBuffer:
    """The newest joint state reordered to the arm's joint order; older than ``max_age`` (s,
    ``clock``'s) it is not handed out (see :meth:`latest`)."""

    def __init__(
        self,
        joint_names: Sequence[str],
        clock: Callable[[], float] = time.monotonic,
        max_age: float | None = None,
    ) -> None:
        self.names = list(joint_names)
        self._q: FloatArray | None = None
        self._at = -math.inf
        self._lock = threading.Lock()
        self.incomplete = 0  # states that lacked one of the arm's joints (or its position)
        self.stale = 0  # reads refused because the newest state was older than max_age
        self.clock = clock
        self.max_age = max_age
        self.handed_at = -math.inf  # arrival (clock's s) of the state latest() last handed out

    def offer(
        self, names: Sequence[str], positions: Sequence[float], at: float | None = None
    ) -> None:
        """One ``sensor_msgs/JointState``'s names and positions (rad), received at ``at``
        (``clock``'s s; default now)."""
        index = {n: i for i, n in enumerate(names)}
        if not all(n in index for n in self.names) or len(positions) < len(names):
            self.incomplete += 1
            return
        q = np.array([positions[index[n]] for n in self.names], dtype=np.float64)
        with self._lock:
            self._q = q
            self._at = self.clock() if at is None else at

    def latest(self) -> FloatArray | None:
        """The newest joint positions (rad, URDF order), or None when none arrived within
        ``max_age`` s (a stale joint state is never controlled from: the loop holds)."""
        with self._lock:
            if self._q is None:
                return None
            if self.max_age is not None and self.clock() - self._at > self.max_age:
                self.stale += 1
                return None
            self.handed_at = self._at
            return self._q.copy()

    def arrived_at(self) -> float:
        """When (``clock``'s s) the state :meth:`latest` last handed out arrived: the live
        loop advances it from there by the commands sent since
        (:meth:`~sracomp.app.loop.IntegratedArm.rebase`)."""
        return self.handed_at


def answers_a_sample(cmd: Any) -> bool:
    """True for a command that is a controller step's answer to the torso sample stamped
    ``cmd.t`` — the ones whose stamp → publish latency means something — and not one of the
    loop's own holds, brakes or stops (those carry a reason)."""
    return not cmd.reason and cmd.t > 0.0


def stamp_seconds(stamp: Any) -> float:
    """A ROS time stamp in s: ROS 1's (secs, nsecs; to_sec) or ROS 2's (sec, nanosec)."""
    if hasattr(stamp, "nanosec"):
        return float(stamp.sec) + 1e-9 * float(stamp.nanosec)
    return float(stamp.to_sec())


class TfTorso(NewestSample):
    """Torso samples from TF messages: ``torso``'s pose in ``world``, given directly (the ROS 1
    bridge, sracomp's players) or as a tree of segments (the ROS 2 bridge; see
    :class:`~sracomp.io.tftree.TfTree`); stamp = the chain's ``header.stamp``. The ROS 1 and
    ROS 2 subscribers hand every ``/tf`` and ``/tf_static`` message to :meth:`on_tf`."""

    def __init__(
        self,
        world: str,
        torso: str,
        clock: Callable[[], float],
        ros_now: Callable[[], float] | None = None,
    ) -> None:
        super().__init__(ros_now)
        self.world, self.torso, self.clock = world.lstrip("/"), torso.lstrip("/"), clock
        self.tree = TfTree()

    def wanted(self) -> set[str] | None:
        """The child frames worth recording: once the torso's chain is known only its links
        (the bridge sends 23 transforms per update, 5 of them on T8's chain); until then, and
        whenever it breaks, every one (None)."""
        chain = self.tree.chain(self.world, self.torso)
        return set(chain) if chain else None

    def on_links(self, links: Sequence[tuple[Any, ...]], static: bool = False) -> None:
        """Transforms (parent, child, stamp s, position m, quaternion w, x, y, z), recorded;
        when the torso's chain is complete its world pose is offered."""
        if not links:
            return
        for parent, child, stamp, p, q in links:
            self.tree.update(parent, child, stamp, p, q, static)
        found = self.tree.lookup(self.world, self.torso)
        if found is not None:
            self.offer(TorsoSample(found[0], found[1], found[2]), self.clock())

    def on_tf(self, transforms: Sequence[Any], static: bool = False) -> None:
        """One TF message's transforms as message objects (ROS 1 and ROS 2 have the same
        fields), those :meth:`wanted` handed to :meth:`on_links`."""
        wanted = self.wanted()
        links = []
        for tr in transforms:
            child = tr.child_frame_id.lstrip("/")
            if wanted is None or child in wanted:
                t, r = tr.transform.translation, tr.transform.rotation
                links.append((tr.header.frame_id.lstrip("/"), child,
                              stamp_seconds(tr.header.stamp), (t.x, t.y, t.z),
                              (r.w, r.x, r.y, r.z)))  # fmt: skip
        self.on_links(links, static)


def sample_from_state(state: Any) -> TorsoSample:
    """A torso sample from one LinkState of either bridge (ROS 1 xsens_mvn_ros_msgs, ROS 2
    xsens_mvn_msgs: the same fields): its stamp (s), pose (m; ROS's x, y, z, w quaternion
    reordered to w, x, y, z) and twist (the suit's velocity channel: m/s, rad/s)."""
    pose, tw = state.pose, state.twist
    r = pose.orientation
    return TorsoSample(
        stamp_seconds(state.header.stamp),
        np.array([pose.position.x, pose.position.y, pose.position.z]),
        np.array([r.w, r.x, r.y, r.z]),
        np.array([tw.linear.x, tw.linear.y, tw.linear.z]),
        np.array([tw.angular.x, tw.angular.y, tw.angular.z]),
    )


def sample_from_pose(msg: Any) -> TorsoSample:
    """A torso sample from a ``geometry_msgs/PoseStamped`` (ROS 1 and ROS 2: the same fields):
    its stamp (s) and pose (m; ROS's x, y, z, w quaternion reordered to w, x, y, z)."""
    p, r = msg.pose.position, msg.pose.orientation
    return TorsoSample(stamp_seconds(msg.header.stamp), np.array([p.x, p.y, p.z]),
                       np.array([r.w, r.x, r.y, r.z]))  # fmt: skip


class PoseTorso(NewestSample):
    """Torso samples from a ``geometry_msgs/PoseStamped`` topic (any tracker's pose; no
    velocity channel). The ROS 1 and ROS 2 subscribers hand every message to :meth:`on_pose`."""

    def __init__(
        self, clock: Callable[[], float], ros_now: Callable[[], float] | None = None
    ) -> None:
        super().__init__(ros_now)
        self.clock = clock

    def on_pose(self, msg: Any) -> None:
        """Offer one pose message's sample."""
        self.offer(sample_from_pose(msg), self.clock())


def controller_namespace(command_topic: str, suffix: str) -> str | None:
    """The controller whose command topic ``command_topic`` is (``/ns/NAME`` + ``suffix``, e.g.
    ROS 1's ``/command``, ROS 2's ``/commands``): ``/ns/NAME``; None for another topic."""
    topic = "/" + command_topic.strip("/")
    if not topic.endswith(suffix) or topic == suffix:
        return None
    return topic[: -len(suffix)]


class LinkStatesTorso(NewestSample):
    """Torso samples from a bridge's LinkStateArray: the state whose ``header.frame_id`` names
    the torso (``skeleton_t8``, or ``t8``). The ROS 1 and ROS 2 subscribers hand every
    message's ``states`` to :meth:`on_states`."""

    def __init__(
        self, torso: str, clock: Callable[[], float], ros_now: Callable[[], float] | None = None
    ) -> None:
        super().__init__(ros_now)
        self.names = {torso.lower(), torso.lower().removeprefix("skeleton_")}
        self.clock = clock

    def on_states(self, states: Sequence[Any]) -> None:
        """Offer the torso's state of one message (the first that matches)."""
        for st in states:
            if st.header.frame_id.lstrip("/").lower() in self.names:
                self.offer(sample_from_state(st), self.clock())
                return


@dataclass
class NodeSetup:
    """A node's arm, mount, controller, live-loop settings and start posture."""

    arm: Any
    mount: Any
    controller: Any
    live: Any
    q0: FloatArray


def option_parser(prog: str, doc: str | None, defaults: dict[str, Any]) -> argparse.ArgumentParser:
    """The command line of a ROS program (ROS 1 or ROS 2): one option per parameter, with its
    help line (:data:`OPTION_HELP`) and default; a bool is ``--name`` / ``--no-name``. Every
    option is left unset (None) so that a ROS parameter can fill it (see the front ends'
    ``start_node`` / ``start_program``), then its default."""
    from sracomp.config import format_value

    p = argparse.ArgumentParser(prog=prog, description=(doc or "").splitlines()[0])
    for name, default in defaults.items():
        flag = f"--{name.replace('_', '-')}"
        shown = format_value(default) if default != "" else "unset"
        text = f"{OPTION_HELP.get(name, '')} (default: {shown})".strip().replace("%", "%%")
        if isinstance(default, bool):
            p.add_argument(flag, dest=name, action=argparse.BooleanOptionalAction, default=None,
                           help=text)  # fmt: skip
        else:
            p.add_argument(flag, dest=name, default=None, type=type(default), help=text)
    return p


def check_positive(args: argparse.Namespace, names: Sequence[str]) -> None:
    """Each option of ``names`` must be a finite number > 0 (a node's or driver's rates and
    times); a ConfigError naming the first that is not."""
    from sracomp.errors import ConfigError

    for name in names:
        try:
            value = float(getattr(args, name))
        except (TypeError, ValueError):
            raise ConfigError(f"{name} must be a number, not {getattr(args, name)!r}") from None
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(f"{name} must be a finite number > 0, not {value!r}")


def driver_setup(args: argparse.Namespace, say: Callable[[str], None]) -> Any:
    """A simulated driver's arm, mount and start posture from the node's robot options (the
    one builder: the same mount and posture as the node given the same options; no kernels
    compiled) after checking its ``rate`` and ``command_timeout``. Raises SracompError."""
    from sracomp.app.setup import build_setup

    rates = ("rate", "command_timeout", "tf_rate")
    check_positive(args, [name for name in rates if hasattr(args, name)])
    return build_setup(RobotOptions.from_namespace(args), None, say, warm=False)


def build_node(args: argparse.Namespace, say: Callable[[str], None] | None = None) -> NodeSetup:
    """The controller a node runs, from its options (the robot options of ``sracomp run``,
    ``method``, ``rate``, ``still_time``, ``timeout``, ``rehome_after``): the one builder,
    :func:`sracomp.app.setup.build_setup`, and the live controller of ``sracomp run``; the
    kernels are compiled if numba's cache lacks them (on two cores; ``say``, e.g. the node's
    logger, is told) and warmed at the start posture. Raises SracompError."""
    from sracomp.app.builder import build_live_controller
    from sracomp.app.setup import build_setup
    from sracomp.errors import ConfigError

    check_positive(args, ("rate", "still_time", "timeout", "rehome_after"))
    if not isinstance(args.method, str):
        raise ConfigError(f"method must be a string, not {args.method!r}")
    setup = build_setup(RobotOptions.from_namespace(args), None, say or (lambda _text: None))
    controller, live = build_live_controller(
        setup.arm,
        setup.mount,
        args.method,
        float(args.rate),
        setup.controller,
        setup.pinned,
        still_time=float(args.still_time),
        timeout=float(args.timeout),
        rehome_after=float(args.rehome_after),
    )
    controller.warm_up(setup.q0)  # the kernels load before the first real step, not during it
    return NodeSetup(setup.arm, setup.mount, controller, live, setup.q0)


class CommandRecord:
    """What a node's command publisher remembers (ROS 1 and ROS 2 alike): the last command,
    the stamp → publish latencies (s, the ROS clock ``ros_now``) of the commands that answer a
    sample, the process age at the first command (s)."""

    def __init__(self, ros_now: Callable[[], float]) -> None:
        self.ros_now = ros_now
        self.latencies: list[float] = []
        self.last: Any = None
        self.first_command_age: float | None = None

    def sent(self, cmd: Any) -> None:
        """Note one published command."""
        self.last = cmd
        if self.first_command_age is None:
            self.first_command_age = process_age()
        if answers_a_sample(cmd):
            self.latencies.append(self.ros_now() - cmd.t)


def diagnostic_array(classes: Sequence[type], info: dict[str, object],
                     values: dict[str, object]) -> Any:  # fmt: skip
    """The node's ``diagnostic_msgs/DiagnosticArray`` (ROS 1 or ROS 2: ``classes`` are that
    middleware's DiagnosticArray, DiagnosticStatus and KeyValue, which take the same fields):
    OK while the loop runs, WARN otherwise, the loop's state as message, ``values`` as
    key/values (:func:`status_values`). The caller stamps and publishes it."""
    array_cls, status_cls, kv_cls = classes
    state = str(info["state"])
    level = status_cls.OK if state == LoopState.RUNNING else status_cls.WARN
    status = status_cls(
        level=level,
        name="sracomp compensation",
        message=state,
        hardware_id="sracomp",
        values=[kv_cls(key=k, value=str(v)) for k, v in values.items()],
    )
    return array_cls(status=[status])


def judge_controller(joint_names: Sequence[str], params: dict[str, Any]) -> tuple[bool | None, str]:
    """The velocity controller's parameters (``joints``, ``interface_name``: None where it has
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


def check_controller_joints(joint_names: Sequence[str], listed: str) -> None:
    """The controller's joints as given (``controller_joints``, comma-separated) must be the
    URDF's, in its order (:func:`judge_controller`): the command's i-th value drives the
    controller's i-th joint. ConfigError otherwise."""
    from sracomp.errors import ConfigError

    if not listed:
        return
    names = [n.strip() for n in listed.split(",") if n.strip()]
    verdict, why = judge_controller(joint_names, {"joints": names})
    if verdict is not True:
        raise ConfigError(f"controller_joints {listed!r}: {why}")


def unchecked_warning(joint_names: Sequence[str], why: str) -> str:
    """The warning a node logs when the controller's joint order cannot be checked."""
    return (f"sracomp: {why}, so the command's joint order (the URDF's: "
            f"{', '.join(joint_names)}) is not checked against the controller's (set "
            "controller_joints to check it)")  # fmt: skip


#: How long a node waits for the velocity controller's parameters before it says they are not
#: checked and goes on (s); until then it commands nothing.
CONTROLLER_CHECK_WAIT = 2.0


def check_source(name: object, sources: Sequence[str]) -> None:
    """``source`` must be one of the node's ``sources``; ConfigError otherwise."""
    from sracomp.errors import ConfigError

    if name not in sources:
        raise ConfigError(f"source must be one of {', '.join(sources)}, not {name!r}")


class SimulatedJoints:
    """A simulated driver's arm: the newest valid velocity command (rad/s, URDF order)
    integrated within the arm's speed and position limits; a command older than ``timeout``
    (s of ``clock``) counts as zero, as ros_control's velocity controllers stop on a stale
    one. ROS 1 and ROS 2 drivers feed :meth:`offer` from their subscriber and call
    :meth:`tick` at their rate."""

    def __init__(self, arm: Any, q0: FloatArray, timeout: float, clock: Callable[[], float],
                 log: bool = False) -> None:  # fmt: skip
        self.arm, self.timeout, self.clock = arm, float(timeout), clock
        self.q = np.array(q0, dtype=np.float64)
        self._cmd = np.zeros(arm.n)
        self._at = -math.inf
        self._last: float | None = None
        self._lock = threading.Lock()
        self.ignored = 0
        self.log: list[list[float]] | None = [] if log else None

    def offer(self, data: Sequence[float]) -> bool:
        """One command message's values; False (counted in ``ignored``) when it does not have
        one finite value per joint."""
        values = np.asarray(data, dtype=np.float64)
        if values.shape != (self.arm.n,) or not np.all(np.isfinite(values)):
            self.ignored += 1
            return False
        with self._lock:
            self._cmd, self._at = values, self.clock()
        return True

    def tick(self, now: float) -> FloatArray:
        """Integrate from the last tick to ``now`` (s of ``clock``); the joint velocity applied
        (rad/s). ``q`` is then the joints' new positions (rad)."""
        lim = self.arm.limits
        dt = 0.0 if self._last is None else max(0.0, now - self._last)
        self._last = now
        with self._lock:
            cmd = self._cmd if now - self._at <= self.timeout else np.zeros(self.arm.n)
        qdot = np.clip(cmd, -lim.velocity, lim.velocity)
        self.q = np.clip(self.q + qdot * dt, lim.lower, lim.upper)
        if self.log is not None:
            self.log.append([time.monotonic(), *self.q.tolist()])
        return qdot


class SessionRecorder:
    """A node's mount-calibration session (``session``: FILE.csv, the format ``sracomp
    calibrate`` reads): each valid torso sample with the joints at its arrival and, with a
    ``tracked`` EE marker (a function giving its latest position in m, or None while there is
    none), the tracker's columns. The live loop calls :meth:`on_sample`. ROS 1 and ROS 2
    alike; the writer's errors are one-line SracompErrors."""

    def __init__(self, path: str, joint_names: Sequence[str],
                 tracked: Callable[[], FloatArray | None] | None = None) -> None:  # fmt: skip
        from sracomp.io.session_csv import SessionWriter

        self.tracked = tracked
        self.writer = SessionWriter(path, joint_names, tracker=tracked is not None)

    def on_sample(self, sample: TorsoSample, q: FloatArray, arrival: float) -> None:
        """One torso sample, the joints at its arrival (rad), its arrival (s)."""
        marker = self.tracked() if self.tracked is not None else None
        self.writer.write(arrival, sample.p, sample.q, q, marker)

    def close(self) -> str:
        """Finish the file; the line a node logs."""
        rows = self.writer.rows
        return f"sracomp: calibration session, {rows} samples in {self.writer.close()}"


def process_age() -> float:
    """Seconds since this process started (Linux: /proc), for start-up → first command."""
    import os

    with open("/proc/self/stat") as f:
        start_ticks = float(f.read().rsplit(")", 1)[1].split()[19])
    with open("/proc/uptime") as f:
        uptime = float(f.read().split()[0])
    return uptime - start_ticks / os.sysconf("SC_CLK_TCK")


def write_json(path: str, data: object) -> str | None:
    """``data`` as JSON in ``path``, atomically (:func:`sracomp.evaluation.runs.write_json`: a
    reader never sees half a file); None, or the one-line reason it could not be written
    (called as a process stops: it never raises)."""
    from pathlib import Path

    from sracomp.io.atomic import write_json as write_atomically

    try:
        write_atomically(Path(path), data)
    except OSError as exc:
        return f"cannot write {path}: {exc.strerror or exc}"
    return None


def write_joints_log(path: str, joint_names: Sequence[str], ticks: list[list[float]]) -> str | None:
    """A simulated driver's ``joints_log``: its joints at every tick, rows of
    ``time.monotonic`` (s) and the positions (rad) in ``joint_names``' order, as JSON (see
    :func:`write_json`)."""
    return write_json(path, {"joint_names": list(joint_names), "ticks": ticks})


def write_steps_log(path: str, summary: Any) -> str | None:
    """A node's ``steps_log``: the EE position held and each running step's times and torso
    sample (:attr:`~sracomp.app.loop.LiveSummary.step_log`), as JSON (see :func:`write_json`)."""
    return write_json(path, {"home_ee": summary.home_ee, "steps": summary.step_log})


def final_report(
    summary: Any, stamp_latencies: Sequence[float], first_command_age: float | None
) -> str:
    """A node's last line: ``sracomp summary: {json}`` — the loop's report plus the stamp →
    command latency p50 / p99 (ms, ROS clock) and the process start → first command time (s)."""
    import json

    out = dict(summary.report())
    lat = np.asarray(stamp_latencies, dtype=np.float64) * 1000.0
    out["stamp_to_command_p50_ms"] = round(float(np.percentile(lat, 50)), 3) if lat.size else None
    out["stamp_to_command_p99_ms"] = round(float(np.percentile(lat, 99)), 3) if lat.size else None
    out["first_command_s"] = None if first_command_age is None else round(first_command_age, 2)
    return f"sracomp summary: {json.dumps(out)}"


def status_values(
    info: dict[str, object], source: Any, joints: JointStateBuffer, latencies: Sequence[float]
) -> dict[str, object]:
    """The key/values of a node's ``diagnostic_msgs/DiagnosticStatus`` from the live loop's
    status ``info``, the torso source's and joint states' counters and the latest stamp →
    command latencies (s)."""
    lat = list(latencies)[-60:]
    recent = np.asarray(list(latencies)[-600:]) * 1000.0
    return {
        "state": info["state"],
        "samples": info["samples"],
        "commands": info["commands"],
        "controller": info["controller"],
        "latency_stamp_to_command_ms": f"{1000 * float(np.mean(lat)):.3f}" if lat else "",
        "latency_p50_ms": f"{np.percentile(recent, 50):.3f}" if recent.size else "",
        "latency_p99_ms": f"{np.percentile(recent, 99):.3f}" if recent.size else "",
        "stale_reaction_ms": (
            "" if info["stale_reaction_ms"] is None else f"{info['stale_reaction_ms']:.1f}"
        ),
        "ee_error_rms_mm": (
            "" if info.get("ee_error_rms_mm") is None else f"{info['ee_error_rms_mm']:.3f}"
        ),
        "torso_samples_dropped": source.dropped,
        "torso_samples_from_the_future": source.future,
        "joint_states_incomplete": joints.incomplete,
        "joint_states_stale": joints.stale,
    }

"""rospy pieces shared by the nodes: torso sources, joint states, parameters, messages.

Imported only where rospy exists (Debian's python3-rospy; run with ``.venv-ros`` or
``/usr/bin/python3``).
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sracomp.errors import SracompError
from sracomp.motion.trajectory import TorsoSample
from sracomp.ros.messages import LINK_STATE_ARRAY_TYPE, LINK_STATE_TYPE, genpy_full_text
from sracomp.spatial import FloatArray


def import_rospy() -> Any:
    """rospy, or a one-line error saying how to get it."""
    try:
        import rospy
    except ImportError:
        raise SracompError(
            "the ROS nodes need rospy (Debian: apt-get install python3-rospy python3-tf2-ros); "
            "run them with a Python that sees it, e.g. `make .venv-ros` then "
            ".venv-ros/bin/sracomp ros ..."
        ) from None
    return rospy


def _vec(v: Any) -> FloatArray:
    return np.array([v.x, v.y, v.z])


def sample_from_ros(
    stamp: Any, position: Any, orientation: Any, linear: Any = None, angular: Any = None
) -> TorsoSample:
    """A torso sample from ROS messages: the stamp (s), a position (m), a quaternion (ROS's
    x, y, z, w order, here reordered to w, x, y, z) and optionally the twist (m/s, rad/s)."""
    r = orientation
    return TorsoSample(
        stamp.to_sec(),
        _vec(position),
        np.array([r.w, r.x, r.y, r.z]),
        None if linear is None else _vec(linear),
        None if angular is None else _vec(angular),
    )


def link_state_classes() -> tuple[type, type]:
    """xsens_mvn_ros_msgs/LinkStateArray and LinkState, generated at run time with genpy (the
    bridge's message package is not installed)."""
    import genpy.dynamic

    classes = genpy.dynamic.generate_dynamic(LINK_STATE_ARRAY_TYPE, genpy_full_text())
    return classes[LINK_STATE_ARRAY_TYPE], classes[LINK_STATE_TYPE]


class _Newest:
    """The newest torso sample from a callback thread, handed to the loop's poll()."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._sample: TorsoSample | None = None
        self._last_t = -math.inf
        self.last_arrival = math.nan
        self.last_stamp = math.nan  # ROS time (s) of the newest sample
        self.pending_arrival = math.nan
        self.received = 0
        self.dropped = 0

    def offer(self, sample: TorsoSample, arrival: float) -> None:
        with self._cond:
            self.received += 1
            if not sample.t > self._last_t:
                self.dropped += 1
                return
            self._last_t = sample.t
            self._sample = sample
            self.last_stamp = sample.t
            self.pending_arrival = arrival
            self._cond.notify()

    def poll(self, timeout: float) -> TorsoSample | None:
        with self._cond:
            if self._sample is None:
                self._cond.wait(timeout)
            sample, self._sample = self._sample, None
            if sample is not None:
                self.last_arrival = self.pending_arrival
            return sample


class TfTorsoSource(_Newest):
    """Torso samples from ``/tf``: the transform ``world_frame`` → ``torso_frame`` (the bridge
    publishes it directly), time stamp = ``header.stamp``."""

    def __init__(
        self, rospy: Any, world_frame: str, torso_frame: str, clock: Callable[[], float]
    ) -> None:
        from tf2_msgs.msg import TFMessage

        super().__init__()
        self.world, self.torso, self.clock = world_frame, torso_frame, clock
        self.sub = rospy.Subscriber("/tf", TFMessage, self._on_tf, queue_size=50, tcp_nodelay=True)

    def _on_tf(self, msg: Any) -> None:
        for tr in msg.transforms:
            if (
                tr.header.frame_id.lstrip("/") == self.world
                and tr.child_frame_id.lstrip("/") == self.torso
            ):
                pose = tr.transform
                self.offer(
                    sample_from_ros(tr.header.stamp, pose.translation, pose.rotation), self.clock()
                )


class LinkStatesTorsoSource(_Newest):
    """Torso samples from ``/xsens/link_states`` (the state named ``torso_link``; its twist is
    the velocity)."""

    def __init__(self, rospy: Any, topic: str, torso_link: str, clock: Callable[[], float]) -> None:
        super().__init__()
        self.names = {torso_link.lower(), torso_link.lower().removeprefix("skeleton_")}
        self.clock = clock
        self.sub = rospy.Subscriber(
            topic, link_state_classes()[0], self._on_states, queue_size=50, tcp_nodelay=True
        )

    def _on_states(self, msg: Any) -> None:
        for st in msg.states:
            if st.header.frame_id.lstrip("/").lower() in self.names:
                self.offer(
                    sample_from_ros(
                        st.header.stamp,
                        st.pose.position,
                        st.pose.orientation,
                        st.twist.linear,
                        st.twist.angular,
                    ),
                    self.clock(),
                )
                return


class JointStates:
    """The newest ``sensor_msgs/JointState``, reordered to the arm's joint order; older than
    ``max_age`` (s, ``clock``'s) it is not handed out (see :meth:`latest`)."""

    def __init__(
        self,
        rospy: Any,
        topic: str,
        joint_names: Sequence[str],
        clock: Callable[[], float] = time.monotonic,
        max_age: float | None = None,
    ) -> None:
        from sensor_msgs.msg import JointState

        self.names = list(joint_names)
        self._q: FloatArray | None = None
        self._at = -math.inf
        self._lock = threading.Lock()
        self.incomplete = 0
        self.stale = 0  # reads refused because the newest state was older than max_age
        self.clock = clock
        self.max_age = max_age
        self.sub = rospy.Subscriber(topic, JointState, self._on_js, queue_size=10, tcp_nodelay=True)

    def _on_js(self, msg: Any) -> None:
        index = {n: i for i, n in enumerate(msg.name)}
        if not all(n in index for n in self.names) or len(msg.position) < len(msg.name):
            self.incomplete += 1
            return
        q = np.array([msg.position[index[n]] for n in self.names], dtype=np.float64)
        with self._lock:
            self._q = q
            self._at = self.clock()

    def latest(self) -> FloatArray | None:
        """The newest joint positions (rad, URDF order), or None when none arrived within
        ``max_age`` s (a stale joint state is never controlled from: the loop holds)."""
        with self._lock:
            if self._q is None:
                return None
            if self.max_age is not None and self.clock() - self._at > self.max_age:
                self.stale += 1
                return None
            return self._q.copy()


def node_options(prog: str, doc: str | None, defaults: dict[str, Any]) -> argparse.ArgumentParser:
    """The command-line options of a node: one per default (a bool becomes a flag)."""
    p = argparse.ArgumentParser(prog=prog, description=(doc or "").splitlines()[0])
    for name, default in defaults.items():
        flag = f"--{name.replace('_', '-')}"
        if isinstance(default, bool):
            p.add_argument(flag, dest=name, action="store_true")
        else:
            p.add_argument(flag, dest=name, default=default, type=type(default))
    return p


def start_node(
    rospy: Any,
    name: str,
    parser: argparse.ArgumentParser,
    defaults: dict[str, Any],
    argv: Sequence[str] | None,
    **init: Any,
) -> argparse.Namespace:
    """Parse the options (without ROS remappings), start the node, then fill every option left
    at its default from the node's private parameters."""
    full = [sys.argv[0], *(sys.argv[1:] if argv is None else argv)]
    args = parser.parse_args(rospy.myargv(full)[1:])
    rospy.init_node(name, argv=full, **init)
    ros_params(rospy, args, defaults)
    return args


def ros_params(rospy: Any, args: argparse.Namespace, defaults: dict[str, Any]) -> None:
    """Fill every option left at its default from the node's private ROS parameters (~name)."""
    for name, default in defaults.items():
        if getattr(args, name) == default and rospy.has_param(f"~{name}"):
            setattr(args, name, rospy.get_param(f"~{name}"))


def transform_msg(parent: str, child: str, stamp: Any, p: FloatArray, q: FloatArray) -> Any:
    """geometry_msgs/TransformStamped of a pose (m; quaternion w, x, y, z)."""
    from geometry_msgs.msg import TransformStamped

    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = (
        float(p[0]),
        float(p[1]),
        float(p[2]),
    )
    r = msg.transform.rotation
    r.w, r.x, r.y, r.z = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    return msg

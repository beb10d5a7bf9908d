"""rospy pieces shared by the nodes: torso sources, joint states, parameters, messages.

Imported only where rospy exists (Debian's python3-rospy; run with ``.venv-ros`` or
``/usr/bin/python3``).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from sracomp.app.node.controller_check import controller_namespace
from sracomp.app.node.sources import JointStateBuffer, LinkStatesTorso, PoseTorso, TfTorso
from sracomp.app.stopping import stop_on_signals
from sracomp.errors import SracompError
from sracomp.io.ros_messages import LINK_STATE_ARRAY_TYPE, LINK_STATE_TYPE, genpy_full_text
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


def link_state_classes() -> tuple[type, type]:
    """xsens_mvn_ros_msgs/LinkStateArray and LinkState, generated at run time with genpy (the
    bridge's message package is not installed)."""
    import genpy.dynamic

    classes = genpy.dynamic.generate_dynamic(LINK_STATE_ARRAY_TYPE, genpy_full_text())
    return classes[LINK_STATE_ARRAY_TYPE], classes[LINK_STATE_TYPE]


class TfTorsoSource(TfTorso):
    """Torso samples from ``/tf`` and ``/tf_static`` (rospy; see
    :class:`~sracomp.app.node.sources.TfTorso`)."""

    def __init__(
        self, rospy: Any, world_frame: str, torso_frame: str, clock: Callable[[], float]
    ) -> None:
        from tf2_msgs.msg import TFMessage

        super().__init__(world_frame, torso_frame, clock, ros_now=rospy.get_time)
        self.sub = rospy.Subscriber(
            "/tf", TFMessage, lambda m: self.on_tf(m.transforms), queue_size=50,
            tcp_nodelay=True,
        )  # fmt: skip
        self.sub_static = rospy.Subscriber(
            "/tf_static", TFMessage, lambda m: self.on_tf(m.transforms, static=True),
            queue_size=50,
        )  # fmt: skip


class LinkStatesTorsoSource(LinkStatesTorso):
    """Torso samples from ``/xsens/link_states`` (rospy; see
    :class:`~sracomp.app.node.sources.LinkStatesTorso`)."""

    def __init__(self, rospy: Any, topic: str, torso_link: str, clock: Callable[[], float]) -> None:
        super().__init__(torso_link, clock, ros_now=rospy.get_time)
        self.sub = rospy.Subscriber(
            topic, link_state_classes()[0], lambda m: self.on_states(m.states), queue_size=50,
            tcp_nodelay=True,
        )  # fmt: skip


class PoseTorsoSource(PoseTorso):
    """Torso samples from a ``geometry_msgs/PoseStamped`` topic (rospy; see
    :class:`~sracomp.app.node.sources.PoseTorso`)."""

    def __init__(self, rospy: Any, topic: str, clock: Callable[[], float]) -> None:
        from geometry_msgs.msg import PoseStamped

        super().__init__(clock, ros_now=rospy.get_time)
        self.sub = rospy.Subscriber(topic, PoseStamped, self.on_pose, queue_size=50,
                                    tcp_nodelay=True)  # fmt: skip


def controller_parameters(rospy: Any, command_topic: str) -> dict[str, Any] | None:
    """The ros_control controller's parameters on the parameter server for a command topic
    ``/NAME/command``: ``joints`` and the interface its ``type`` names
    (``velocity_controllers/…`` → velocity); None when the topic is not a controller's or the
    server has no parameters for it (not loaded yet, or another driver)."""
    ns = controller_namespace(command_topic, "/command")
    if ns is None or not rospy.has_param(ns):
        return None
    kind = str(rospy.get_param(f"{ns}/type", ""))
    interface = kind.split("_controllers/")[0] if "_controllers/" in kind else None
    return {"joints": rospy.get_param(f"{ns}/joints", None), "interface_name": interface}


class JointStates(JointStateBuffer):
    """The newest ``sensor_msgs/JointState`` on ``topic`` (see
    :class:`~sracomp.app.node.sources.JointStateBuffer`)."""

    def __init__(
        self,
        rospy: Any,
        topic: str,
        joint_names: Sequence[str],
        clock: Callable[[], float] = time.monotonic,
        max_age: float | None = None,
    ) -> None:
        from sensor_msgs.msg import JointState

        super().__init__(joint_names, clock, max_age)
        self.sub = rospy.Subscriber(
            topic, JointState, lambda m: self.offer(m.name, m.position), queue_size=10,
            tcp_nodelay=True,
        )  # fmt: skip


def start_node(
    rospy: Any,
    name: str,
    parser: argparse.ArgumentParser,
    defaults: dict[str, Any],
    argv: Sequence[str] | None,
) -> tuple[argparse.Namespace, list[bool]]:
    """Parse the options (without ROS remappings), start the node, then fill every option left
    at its default from the node's private parameters. Returns them and the stop flag of our
    own signal handling (:func:`~sracomp.app.stopping.stop_on_signals`), in place of rospy's:
    rospy's handler runs its whole shutdown (the master's XML-RPC, every connection's close)
    inside the signal, wherever the main thread was — mid-publish, say; a process of ours
    ends its loop on the flag (the node sending its last zero command while the publisher is
    open) and shuts rospy down from the main thread. With rospy's, the simulated driver once
    in some twenty runs did not exit within 30 s of SIGINT (never reproduced at will)."""
    full = [sys.argv[0], *(sys.argv[1:] if argv is None else argv)]
    args = parser.parse_args(rospy.myargv(full)[1:])
    rospy.init_node(name, argv=full, disable_signals=True)
    stop = stop_on_signals()
    ros_params(rospy, args, defaults)
    return args, stop


def ros_params(rospy: Any, args: argparse.Namespace, defaults: dict[str, Any]) -> None:
    """Fill every option not given on the command line from the node's private ROS parameter
    of the same name (~name), else its default."""
    for name, default in defaults.items():
        if getattr(args, name) is None:
            setattr(args, name, rospy.get_param(f"~{name}", default))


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

"""Message definitions the Xsens bridge uses that no installed package provides.

The lab's Xsens-to-ROS bridge (hrii-iit/xsens_mvn_ros) publishes ``/xsens/link_states`` as
``xsens_mvn_ros_msgs/LinkStateArray``; its message package is not installed here, so the
classes are generated at run time from these definitions (genpy for rospy, rosbags' type
system for bags). The fields are the ones the bridge's public sources declare; ROS 1 computes
the md5 sum from them, so a subscriber built from these texts connects to the real bridge.
"""

from __future__ import annotations

LINK_STATE = """\
Header header
geometry_msgs/Pose pose
geometry_msgs/Twist twist
geometry_msgs/Accel accel
"""

LINK_STATE_ARRAY = """\
Header header
LinkState[] states
"""

#: tf2_msgs/TFMessage (absent from rosbags' ROS 1 type store).
TF_MESSAGE = """\
geometry_msgs/TransformStamped[] transforms
"""

PACKAGE = "xsens_mvn_ros_msgs"
#: The ROS 2 bridge's message package (Xsens' xsens_mvn_ros2): the same two messages, built here
#: from ros2/msgs (tf2_msgs and it are not on PyPI).
BRIDGE2_PACKAGE = "xsens_mvn_msgs"
LINK_STATE_TYPE = f"{PACKAGE}/LinkState"
LINK_STATE_ARRAY_TYPE = f"{PACKAGE}/LinkStateArray"

#: The bridge's TF frame names: parent ``world``, one child ``skeleton_<link>`` per segment.
BRIDGE_LINKS = (
    "pelvis", "l5", "l3", "t12", "t8", "neck", "head",
    "right_shoulder", "right_upper_arm", "right_forearm", "right_hand",
    "left_shoulder", "left_upper_arm", "left_forearm", "left_hand",
    "right_upper_leg", "right_lower_leg", "right_foot", "right_toe",
    "left_upper_leg", "left_lower_leg", "left_foot", "left_toe",
)  # fmt: skip
BRIDGE_FRAMES = tuple(f"skeleton_{link}" for link in BRIDGE_LINKS)
#: The ROS 2 bridge's TF tree: each link's kinematic parent (None: the root, in ``world``), as
#: xsens_mvn_ros2 (xsens_model.hpp, kineticParent) publishes it.
BRIDGE2_PARENTS: dict[str, str | None] = {
    "pelvis": None, "l5": "pelvis", "l3": "l5", "t12": "l3", "t8": "t12", "neck": "t8",
    "head": "neck", "right_shoulder": "t8", "right_upper_arm": "right_shoulder",
    "right_forearm": "right_upper_arm", "right_hand": "right_forearm", "left_shoulder": "t8",
    "left_upper_arm": "left_shoulder", "left_forearm": "left_upper_arm",
    "left_hand": "left_forearm", "right_upper_leg": "pelvis", "right_lower_leg": "right_upper_leg",
    "right_foot": "right_lower_leg", "right_toe": "right_foot", "left_upper_leg": "pelvis",
    "left_lower_leg": "left_upper_leg", "left_foot": "left_lower_leg", "left_toe": "left_foot",
}  # fmt: skip
#: Parent index of every link of BRIDGE_LINKS (−1: the root).
BRIDGE2_PARENT_INDEX = [
    -1 if BRIDGE2_PARENTS[link] is None else BRIDGE_LINKS.index(str(BRIDGE2_PARENTS[link]))
    for link in BRIDGE_LINKS
]
WORLD_FRAME = "world"
TORSO_FRAME = "skeleton_t8"
LINK_STATES_TOPIC = "/xsens/link_states"
DEFAULT_COMMAND_TOPIC = "/joint_group_velocity_controller/command"
#: ROS 2: the bridge publishes ``link_states`` in its node's namespace (none by default), its
#: skeleton as a TF tree (``world`` → ``skeleton_pelvis`` → … → ``skeleton_t8``); ros2_control's
#: ``forward_command_controller/ForwardCommandController`` named ``forward_velocity_controller``
#: takes ``std_msgs/Float64MultiArray`` on ``~/commands``.
ROS2_LINK_STATES_TOPIC = "/link_states"
ROS2_COMMAND_TOPIC = "/forward_velocity_controller/commands"


def genpy_full_text() -> str:
    """The concatenated definition genpy.dynamic expects for LinkStateArray (ROS 1)."""
    sep = "=" * 80
    from_msgs = []
    try:  # the installed geometry_msgs and std_msgs definitions, as rosbag would embed them
        from geometry_msgs.msg import Accel, Pose, Twist  # type: ignore[import-not-found]
        from std_msgs.msg import Header  # type: ignore[import-not-found]

        for cls in (Header, Pose, Twist, Accel):
            from_msgs.append(f"{sep}\nMSG: {cls._type}\n{cls._full_text}")
    except ImportError:  # pragma: no cover - only called where rospy exists
        pass
    return (
        LINK_STATE_ARRAY
        + f"{sep}\nMSG: {LINK_STATE_TYPE}\n{LINK_STATE}"
        + "".join(f"\n{part}" for part in from_msgs)
    )

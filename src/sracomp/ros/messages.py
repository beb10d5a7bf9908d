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
WORLD_FRAME = "world"
TORSO_FRAME = "skeleton_t8"
LINK_STATES_TOPIC = "/xsens/link_states"
DEFAULT_COMMAND_TOPIC = "/joint_group_velocity_controller/command"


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

"""The options of the ROS programs, declared once: the compensation node's (the robot options of
``sracomp run``, the method, the rate, the live loop's times, the torso's source and topics), a
help line for every option name, and the one command-line parser ROS 1 and ROS 2 programs
share.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

from sracomp.app.loop import LiveConfig
from sracomp.app.options import RobotOptions, option_help, robot_defaults
from sracomp.config import field_default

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


#: One help line per option name of every ROS program (node, driver, player, recorder), for
#: their ``--help``; the robot options' and the live loop's come from their declarations.
OPTION_HELP: dict[str, str] = {
    **option_help(RobotOptions),
    **{k: v for k, v in option_help(LiveConfig).items() if k in NODE_DEFAULTS},
    "method": "compensation method (sracomp info describes them; not the oracle)",
    "rate": "Hz: the node's torso stream (one control period per sample), the driver's "
    "joint-state ticks, the player's messages",
    "steps_log": "a JSON file: each step's times and torso sample, the EE held (benchmarks)",
    "source": "where the torso pose comes from: tf | link_states | pose",
    "world_frame": "TF frame the torso pose is measured in",
    "torso_frame": "TF frame of the torso (T8) the arm is mounted on",
    "link_states_topic": "the MVN bridge's LinkStateArray topic",
    "pose_topic": "a geometry_msgs/PoseStamped topic of the torso (source pose)",
    "joint_states_topic": "the arm's sensor_msgs/JointState topic",
    "command_topic": "the velocity controller's Float64MultiArray command topic",
    "controller_joints": "the forward controller's joints, comma-separated (checked against "
    "the arm's; default: asked of the controller)",
    "autostart": "configure and activate at start (off: a lifecycle manager drives the "
    "transitions)",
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

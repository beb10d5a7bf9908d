"""Before a node commands: the velocity controller's joints (and interface) against the arm's,
from what the controller says (ROS 1: the parameter server; ROS 2: its node's parameters) or
what the user lists.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def controller_namespace(command_topic: str, suffix: str) -> str | None:
    """The controller whose command topic ``command_topic`` is (``/ns/NAME`` + ``suffix``, e.g.
    ROS 1's ``/command``, ROS 2's ``/commands``): ``/ns/NAME``; None for another topic."""
    topic = "/" + command_topic.strip("/")
    if not topic.endswith(suffix) or topic == suffix:
        return None
    return topic[: -len(suffix)]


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


def waiting_for(which: str) -> str:
    """The warning a node repeats while the controller's joints have not come (``which``:
    where it asks for them)."""
    return (f"sracomp: waiting for {which}: commanding nothing until they come "
            "(controller_joints names them instead)")  # fmt: skip


def unaskable(command_topic: str, suffix: str) -> str:
    """The one-line error of a command topic whose controller cannot be asked for its joints
    (``suffix``: ROS 1's ``/command``, ROS 2's ``~/commands``) and no ``controller_joints``."""
    return (f"command_topic {command_topic} is not a controller's {suffix}: its joints cannot "
            "be asked, and the arm is never commanded unchecked; give controller_joints (the "
            "controller's joints, comma-separated, in the order it takes them)")  # fmt: skip


#: How often (s) a node that waits for the velocity controller's parameters says so; it
#: commands nothing until they come.
CONTROLLER_CHECK_WAIT = 2.0

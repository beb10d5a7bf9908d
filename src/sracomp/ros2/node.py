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
driver's ``joints_log``, scores the arm from the driver's own joints
(benchmarks/integration/ros_live.py).

Every stop path sends a zero command: deactivate, shutdown, SIGINT/TERM/HUP and the other
signals of :data:`~sracomp.app.stopping.STOP_SIGNALS`, a failure in the loop; no valid torso
sample for ``timeout`` (0.1 s) holds the arm at once.

Run: ``sracomp ros2 node [options] [--ros-args -p name:=value --params-file FILE.yaml]``; every
option is also a ROS 2 parameter of the same name; an option given on the command line wins.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from sracomp.app.node.options import node_defaults
from sracomp.io.ros_messages import (
    ROS2_COMMAND_TOPIC,
    ROS2_LINK_STATES_TOPIC,
)

DEFAULTS: dict[str, Any] = {
    **node_defaults(ROS2_LINK_STATES_TOPIC, ROS2_COMMAND_TOPIC),
    "autostart": True,
}


def parser() -> Any:
    """The node's options (all also ROS 2 parameters of the same name)."""
    from sracomp.app.node.options import option_parser

    return option_parser("sracomp ros2 node", __doc__, DEFAULTS)


def make_node(args: Any, stop: list[bool]) -> Any:
    """The lifecycle node (:class:`sracomp.ros2.lifecycle.CompensationNode`; that module
    imports rclpy, so it is imported only when the node runs)."""
    from sracomp.ros2.lifecycle import CompensationNode

    return CompensationNode(args, stop)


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

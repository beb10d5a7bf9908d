"""``sracomp ros`` and ``sracomp ros2``: a ROS program started by its module's name (the CLI
imports no ROS front end: ros1/ and ros2/ import rospy and rclpy)."""

from __future__ import annotations

import argparse


def cmd_ros(args: argparse.Namespace) -> int:
    """Run one of the ROS 1 nodes (sracomp.ros1.node, sim_driver, tf_player)."""
    from importlib import import_module

    module = {"node": "node", "driver": "sim_driver", "play": "tf_player"}[args.node]
    return int(import_module(f"sracomp.ros1.{module}").main(args.rest))


def cmd_ros2(args: argparse.Namespace) -> int:
    """Run one of the ROS 2 programs (sracomp.ros2: node, sim_driver, player, record, sim)."""
    from importlib import import_module

    module = {"node": "node", "driver": "sim_driver", "play": "player", "record": "record",
              "sim": "sim"}[args.node]  # fmt: skip
    return int(import_module(f"sracomp.ros2.{module}").main(args.rest))


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``sracomp ros`` and ``sracomp ros2``: a ROS program by name (not imported here)."""
    p = sub.add_parser(
        "ros",
        help="ROS 1 nodes: the compensation node, a simulated driver, a TF player (needs rospy)",
        description="Run a ROS 1 program; `sracomp ros PROGRAM --help` lists its options "
        "(each also a private ROS parameter of the same name).",
    )
    p.add_argument(
        "node",
        choices=("node", "driver", "play"),
        help="node: compensation; driver: simulated arm; play: TF player",
    )
    p.add_argument("rest", nargs=argparse.REMAINDER, help="options of that node (see --help)")
    p.set_defaults(func=cmd_ros)

    p = sub.add_parser(
        "ros2",
        help="ROS 2 Jazzy: the compensation node, a simulated driver, a bridge player, a "
        "recorder, the whole loop in one command (needs rclpy: make .venv-ros2)",
        description="Run a ROS 2 program; `sracomp ros2 PROGRAM --help` lists its options "
        "(each also a ROS 2 parameter of the same name).",
    )
    p.add_argument(
        "node",
        choices=("node", "driver", "play", "record", "sim"),
        help="node: compensation (lifecycle); driver: simulated arm; play: bridge player; "
        "record: MCAP bag of a session; sim: driver + node + player",
    )
    p.add_argument("rest", nargs=argparse.REMAINDER, help="options of that program (see --help)")
    p.set_defaults(func=cmd_ros2)

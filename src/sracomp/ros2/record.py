"""Record a ROS 2 session as a rosbag2 in MCAP (Foxglove opens it; ``sracomp replay`` reads it).

Subscribes to the session's topics — the bridge's ``/tf``, ``/tf_static`` and ``/link_states``,
``/joint_states``, the commands and the node's status — takes every message as the serialized
CDR bytes the middleware delivered (nothing is decoded and re-encoded) and writes them with
``rosbags`` (no rosbag2 install needed), each connection with its message definition, so that the
bag is self-describing. The output folder must not exist (a bag is never overwritten); it is
written as ``OUT.partial`` and renamed when the recorder stops, so a killed recording is never
mistaken for a finished one.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sracomp.io.ros_messages import BRIDGE2_PACKAGE, ROS2_COMMAND_TOPIC, ROS2_LINK_STATES_TOPIC

#: Topic → ROS 2 type recorded by default.
TOPICS: dict[str, str] = {
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    ROS2_LINK_STATES_TOPIC: f"{BRIDGE2_PACKAGE}/msg/LinkStateArray",
    "/joint_states": "sensor_msgs/msg/JointState",
    ROS2_COMMAND_TOPIC: "std_msgs/msg/Float64MultiArray",
    "/sracomp/status": "diagnostic_msgs/msg/DiagnosticArray",
}
DEFAULTS: dict[str, Any] = {"out": "", "duration": 0.0}


def _msg_class(ros_type: str) -> Any:
    from importlib import import_module

    package, _, name = ros_type.split("/")
    return getattr(import_module(f"{package}.msg"), name)


def main(argv: Sequence[str] | None = None) -> int:
    """Record until a stop signal (or ``--duration`` s)."""
    from sracomp.errors import SracompError
    from sracomp.ros2.rclio import BackgroundSpin, give_up, plain_node, start_program

    try:
        from rosbags.rosbag2 import StoragePlugin, Writer

        from sracomp.io.bags import typestore

        node, args, stop = start_program("sracomp ros2 record", __doc__, DEFAULTS, argv,
                                         plain_node("sracomp_recorder"))  # fmt: skip
    except (SracompError, ImportError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from rclpy.qos import DurabilityPolicy, QoSProfile

    try:
        if not args.out:
            raise SracompError("--out FOLDER is needed (the bag to write)")
        out = Path(args.out)
        partial = out.with_name(out.name + ".partial")
        for p in (out, partial):
            if p.exists():
                raise SracompError(f"{p} exists; choose a new name (bags are never overwritten)")
        store = typestore(True)
        writer = Writer(partial, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
    except SracompError as exc:
        return give_up(node, "sracomp record", exc)
    lock = threading.Lock()
    counts = dict.fromkeys(TOPICS, 0)
    for topic, ros_type in TOPICS.items():
        conn = writer.add_connection(topic, ros_type, typestore=store)

        def on_raw(data: bytes, conn: Any = conn, topic: str = topic) -> None:
            with lock:
                writer.write(conn, time.time_ns(), data)
                counts[topic] += 1

        qos: Any = 100
        if topic == "/tf_static":
            qos = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(_msg_class(ros_type), topic, on_raw, qos, raw=True)
    spin = BackgroundSpin(node)
    node.get_logger().info(f"sracomp record: {', '.join(TOPICS)} into {out}")
    start = time.monotonic()
    try:
        while not stop[0]:
            if float(args.duration) > 0 and time.monotonic() - start >= float(args.duration):
                break
            time.sleep(0.05)
    finally:
        spin.close()
        with lock:
            writer.close()
        partial.rename(out)
    print(f"recorded {sum(counts.values())} messages into {out}: "
          + ", ".join(f"{t} {n}" for t, n in counts.items() if n))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())

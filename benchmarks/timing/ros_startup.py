"""ROS node start-up: from launching ``sracomp ros node`` to its first /sracomp/status message.

Usage: .venv-ros/bin/python -m benchmarks.timing.ros_startup [--repeat 3]   (needs Debian's rospy
    and
roscore; ``make test`` installs them as root)

Starts a private roscore on a free port, then launches the compensation node ``--repeat`` times,
each time measuring the seconds until its first status message arrives.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    uri = f"http://127.0.0.1:{free_port()}"
    os.environ.update(ROS_MASTER_URI=uri, ROS_HOSTNAME="127.0.0.1")
    port = uri.rsplit(":", 1)[1]
    core = subprocess.Popen(["roscore", "-p", port], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
    import rosgraph
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray

    try:
        while not rosgraph.is_master_online(uri):
            time.sleep(0.1)
        rospy.init_node("ros_startup_bench", anonymous=True, disable_signals=True)
        got: list[float] = []
        rospy.Subscriber("/sracomp/status", DiagnosticArray, lambda m: got.append(time.monotonic()))
        time.sleep(1.0)
        sracomp = str(Path(sys.executable).parent / "sracomp")
        for _ in range(args.repeat):
            got.clear()
            start = time.monotonic()
            node = subprocess.Popen([sracomp, "ros", "node", "--method", "ours"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                    start_new_session=True)  # fmt: skip
            while not got and time.monotonic() - start < 60.0:
                time.sleep(0.01)
            print(f"first status after {got[0] - start:.2f} s" if got else "no status in 60 s")
            os.killpg(node.pid, signal.SIGINT)
            node.wait(timeout=20)
    finally:
        os.killpg(core.pid, signal.SIGINT)
        core.wait(timeout=20)


if __name__ == "__main__":
    main()

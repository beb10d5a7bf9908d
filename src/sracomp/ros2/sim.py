"""The whole ROS 2 loop without hardware, started by one command.

``sracomp ros2 sim [--preset sway | --recording FILE] [--method ours] [--record OUT]``: starts
the simulated ros2_control-like driver, the compensation node and the bridge player (and, with
``--record``, the MCAP recorder) as separate processes with DDS kept on the loopback interface
(:func:`~sracomp.ros2.rclio.loopback_env`), gives the node 5 s to configure (arm, posture,
warm kernels), plays the motion, then stops everything with SIGINT — each node sending its zero
command and printing its summary.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence


def _start(kind: str, options: list[str], env: dict[str, str]) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "sracomp", "ros2", kind, *options], env=env)


def main(argv: Sequence[str] | None = None) -> int:
    """Run driver + node + player (+ recorder) until the motion ends or Ctrl-C."""
    from sracomp.app.stopping import stop_on_signals
    from sracomp.errors import SracompError
    from sracomp.ros2.rclio import import_rclpy, loopback_env

    p = argparse.ArgumentParser(prog="sracomp ros2 sim", description=__doc__.splitlines()[0])
    p.add_argument("--preset", default="sway", help="motion preset (default sway)")
    p.add_argument("--recording", default="", help="play this recording instead of a preset")
    p.add_argument("--method", default="ours", help="compensation method (default ours)")
    p.add_argument("--robot", default="gen3lite", help="built-in arm or URDF")
    p.add_argument("--source", default="tf", choices=("tf", "link_states"))
    p.add_argument("--record", default="", help="record the session into this MCAP bag folder")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this long (s)")
    args = p.parse_args(argv)
    try:
        import_rclpy()
    except SracompError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    env = loopback_env()
    procs = []
    common = ["--robot", args.robot]
    if args.record:
        procs.append(_start("record", ["--out", args.record], env))
    procs.append(_start("driver", common, env))
    procs.append(_start("node", [*common, "--method", args.method, "--source", args.source], env))
    time.sleep(5.0)  # the node configures (arm, posture, warm kernels) before the motion starts
    play = ["--link-states"] if args.source == "link_states" else []
    play += ["--recording", args.recording] if args.recording else ["--preset", args.preset]
    if args.duration > 0:
        play += ["--duration", str(args.duration)]
    player = _start("play", play, env)
    procs.append(player)
    stop = stop_on_signals()  # Ctrl-C, kill, …: every child gets SIGINT and sends its zero
    try:
        while not stop[0] and player.poll() is None:
            time.sleep(0.1)
    finally:
        for proc in reversed(procs):  # player, node, driver, then the recorder (sees the zeros)
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.kill(proc.pid, signal.SIGKILL)
    if any(proc.returncode for proc in procs if proc is not player):
        return 1  # a node failed (its own output says why)
    return 0 if stop[0] else int(player.returncode or 0)


if __name__ == "__main__":
    sys.exit(main())

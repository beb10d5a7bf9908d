"""What the ROS 1 and ROS 2 simulated drivers and players share: the arm built from the node's
options, the newest command integrated within the limits, the players' frame loop, the joints
log.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from sracomp.app.node.options import check_positive
from sracomp.app.node.reports import write_json
from sracomp.app.options import RobotOptions
from sracomp.spatial import FloatArray


def playback(frames: int, loop: bool, duration: float, clock: Callable[[], float],
             stopped: Callable[[], bool]) -> Iterator[int]:  # fmt: skip
    """The frame indices a player sends, ROS 1 and ROS 2 alike: 0 … ``frames`` − 1, again and
    again with ``loop``, until ``duration`` s of ``clock`` have passed (0: no limit) or
    ``stopped()``."""
    start = clock()
    k = 0
    while not stopped():
        if k >= frames:
            if not loop:
                return
            k = 0
        if duration > 0 and clock() - start >= duration:
            return
        yield k
        k += 1


def driver_setup(args: argparse.Namespace, say: Callable[[str], None]) -> Any:
    """A simulated driver's arm, mount and start posture from the node's robot options (the
    one builder: the same mount and posture as the node given the same options; no kernels
    compiled) after checking its ``rate`` and ``command_timeout``. Raises SracompError."""
    from sracomp.app.setup import build_setup

    rates = ("rate", "command_timeout", "tf_rate")
    check_positive(args, [name for name in rates if hasattr(args, name)])
    return build_setup(RobotOptions.from_namespace(args), None, say, warm=False)


class SimulatedJoints:
    """A simulated driver's arm: the newest valid velocity command (rad/s, URDF order)
    integrated within the arm's speed and position limits; a command older than ``timeout``
    (s of ``clock``) counts as zero, as ros_control's velocity controllers stop on a stale
    one. ROS 1 and ROS 2 drivers feed :meth:`offer` from their subscriber and call
    :meth:`tick` at their rate."""

    def __init__(self, arm: Any, q0: FloatArray, timeout: float, clock: Callable[[], float],
                 log: bool = False) -> None:  # fmt: skip
        self.arm, self.timeout, self.clock = arm, float(timeout), clock
        self.q = np.array(q0, dtype=np.float64)
        self._cmd = np.zeros(arm.n)
        self._at = -math.inf
        self._last: float | None = None
        self._lock = threading.Lock()
        self.ignored = 0
        self.log: list[list[float]] | None = [] if log else None

    def offer(self, data: Sequence[float]) -> bool:
        """One command message's values; False (counted in ``ignored``) when it does not have
        one finite value per joint."""
        values = np.asarray(data, dtype=np.float64)
        if values.shape != (self.arm.n,) or not np.all(np.isfinite(values)):
            self.ignored += 1
            return False
        with self._lock:
            self._cmd, self._at = values, self.clock()
        return True

    def tick(self, now: float) -> FloatArray:
        """Integrate from the last tick to ``now`` (s of ``clock``); the joint velocity applied
        (rad/s). ``q`` is then the joints' new positions (rad)."""
        lim = self.arm.limits
        dt = 0.0 if self._last is None else max(0.0, now - self._last)
        self._last = now
        with self._lock:
            cmd = self._cmd if now - self._at <= self.timeout else np.zeros(self.arm.n)
        qdot = np.clip(cmd, -lim.velocity, lim.velocity)
        self.q = np.clip(self.q + qdot * dt, lim.lower, lim.upper)
        if self.log is not None:
            self.log.append([time.monotonic(), *self.q.tolist()])
        return qdot


def write_joints_log(path: str, joint_names: Sequence[str], ticks: list[list[float]]) -> str | None:
    """A simulated driver's ``joints_log``: its joints at every tick, rows of
    ``time.monotonic`` (s) and the positions (rad) in ``joint_names``' order, as JSON (see
    :func:`write_json`)."""
    return write_json(path, {"joint_names": list(joint_names), "ticks": ticks})

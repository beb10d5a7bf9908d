"""What the ROS 1 and ROS 2 compensation nodes share, without either middleware.

The newest torso sample handed from subscriber callbacks to the live loop (with the checks a
ROS stamp needs), the newest joint state in the arm's order, the node's controller built from
its options, and the values of its status message. ``sracomp.ros1.rosio`` (rospy) and
``sracomp.ros2.rclio`` (rclpy) subscribe; everything they receive goes through here.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sracomp.io.tftree import TfTree
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import FloatArray

#: A torso stamp further than this (s) ahead of the receiving node's ROS clock is refused: the
#: loop never waits for a stamp from the future (one TF stamped 10⁶ s ahead would otherwise
#: make every later, true sample look old and be dropped, and the node would never re-home).
FUTURE_TOLERANCE = 0.5

#: Options every compensation node has (ROS 1: private parameters; ROS 2: parameters).
NODE_DEFAULTS: dict[str, Any] = {
    "robot": "gen3lite",
    "base_frame": "",
    "ee_frame": "",
    "mount": "right",
    "method": "rjm",
    "config": "",
    "rate": 120.0,
    "still_time": 1.0,
    "timeout": 0.1,
    "rehome_after": 2.0,
    "steps_log": "",  # a JSON file: each step's times and torso sample, the EE held (benchmarks)
}


class NewestSample:
    """The newest torso sample from a callback thread, handed to the loop's ``poll()``.

    A sample whose stamp does not advance is dropped (``dropped``); one stamped more than
    :data:`FUTURE_TOLERANCE` ahead of ``ros_now()`` (the node's ROS clock, s) is refused
    (``future``) and does not move the newest stamp.
    """

    def __init__(self, ros_now: Callable[[], float] | None = None) -> None:
        self._cond = threading.Condition()
        self._sample: TorsoSample | None = None
        self._last_t = -math.inf
        self._ros_now = ros_now
        self.last_arrival = math.nan
        self.last_stamp = math.nan  # ROS time (s) of the newest sample
        self.pending_arrival = math.nan
        self.received = 0
        self.dropped = 0
        self.future = 0

    def offer(self, sample: TorsoSample, arrival: float) -> None:
        """Hand over one sample received at ``arrival`` (the loop's clock, s)."""
        with self._cond:
            self.received += 1
            if self._ros_now is not None and sample.t > self._ros_now() + FUTURE_TOLERANCE:
                self.future += 1
                return
            if not sample.t > self._last_t:
                self.dropped += 1
                return
            self._last_t = sample.t
            self._sample = sample
            self.last_stamp = sample.t
            self.pending_arrival = arrival
            self._cond.notify()

    def poll(self, timeout: float) -> TorsoSample | None:
        """Wait up to ``timeout`` s for a new sample (the live loop's source interface)."""
        with self._cond:
            if self._sample is None:
                self._cond.wait(timeout)
            sample, self._sample = self._sample, None
            if sample is not None:
                self.last_arrival = self.pending_arrival
            return sample


class JointStateBuffer:
    """The newest joint state reordered to the arm's joint order; older than ``max_age`` (s,
    ``clock``'s) it is not handed out (see :meth:`latest`)."""

    def __init__(
        self,
        joint_names: Sequence[str],
        clock: Callable[[], float] = time.monotonic,
        max_age: float | None = None,
    ) -> None:
        self.names = list(joint_names)
        self._q: FloatArray | None = None
        self._at = -math.inf
        self._lock = threading.Lock()
        self.incomplete = 0  # states that lacked one of the arm's joints (or its position)
        self.stale = 0  # reads refused because the newest state was older than max_age
        self.clock = clock
        self.max_age = max_age
        self.handed_at = -math.inf  # arrival (clock's s) of the state latest() last handed out

    def offer(
        self, names: Sequence[str], positions: Sequence[float], at: float | None = None
    ) -> None:
        """One ``sensor_msgs/JointState``'s names and positions (rad), received at ``at``
        (``clock``'s s; default now)."""
        index = {n: i for i, n in enumerate(names)}
        if not all(n in index for n in self.names) or len(positions) < len(names):
            self.incomplete += 1
            return
        q = np.array([positions[index[n]] for n in self.names], dtype=np.float64)
        with self._lock:
            self._q = q
            self._at = self.clock() if at is None else at

    def latest(self) -> FloatArray | None:
        """The newest joint positions (rad, URDF order), or None when none arrived within
        ``max_age`` s (a stale joint state is never controlled from: the loop holds)."""
        with self._lock:
            if self._q is None:
                return None
            if self.max_age is not None and self.clock() - self._at > self.max_age:
                self.stale += 1
                return None
            self.handed_at = self._at
            return self._q.copy()

    def arrived_at(self) -> float:
        """When (``clock``'s s) the state :meth:`latest` last handed out arrived: the live
        loop advances it from there by the commands sent since
        (:meth:`~sracomp.app.loop.IntegratedArm.rebase`)."""
        return self.handed_at


def answers_a_sample(cmd: Any) -> bool:
    """True for a command that is a controller step's answer to the torso sample stamped
    ``cmd.t`` — the ones whose stamp → publish latency means something — and not one of the
    loop's own holds, brakes or stops (those carry a reason)."""
    return not cmd.reason and cmd.t > 0.0


def stamp_seconds(stamp: Any) -> float:
    """A ROS time stamp in s: ROS 1's (secs, nsecs; to_sec) or ROS 2's (sec, nanosec)."""
    if hasattr(stamp, "nanosec"):
        return float(stamp.sec) + 1e-9 * float(stamp.nanosec)
    return float(stamp.to_sec())


class TfTorso(NewestSample):
    """Torso samples from TF messages: ``torso``'s pose in ``world``, given directly (the ROS 1
    bridge, sracomp's players) or as a tree of segments (the ROS 2 bridge; see
    :class:`~sracomp.io.tftree.TfTree`); stamp = the chain's ``header.stamp``. The ROS 1 and
    ROS 2 subscribers hand every ``/tf`` and ``/tf_static`` message to :meth:`on_tf`."""

    def __init__(
        self,
        world: str,
        torso: str,
        clock: Callable[[], float],
        ros_now: Callable[[], float] | None = None,
    ) -> None:
        super().__init__(ros_now)
        self.world, self.torso, self.clock = world.lstrip("/"), torso.lstrip("/"), clock
        self.tree = TfTree()

    def wanted(self) -> set[str] | None:
        """The child frames worth recording: once the torso's chain is known only its links
        (the bridge sends 23 transforms per update, 5 of them on T8's chain); until then, and
        whenever it breaks, every one (None)."""
        chain = self.tree.chain(self.world, self.torso)
        return set(chain) if chain else None

    def on_links(self, links: Sequence[tuple[Any, ...]], static: bool = False) -> None:
        """Transforms (parent, child, stamp s, position m, quaternion w, x, y, z), recorded;
        when the torso's chain is complete its world pose is offered."""
        if not links:
            return
        for parent, child, stamp, p, q in links:
            self.tree.update(parent, child, stamp, p, q, static)
        found = self.tree.lookup(self.world, self.torso)
        if found is not None:
            self.offer(TorsoSample(found[0], found[1], found[2]), self.clock())

    def on_tf(self, transforms: Sequence[Any], static: bool = False) -> None:
        """One TF message's transforms as message objects (ROS 1 and ROS 2 have the same
        fields), those :meth:`wanted` handed to :meth:`on_links`."""
        wanted = self.wanted()
        links = []
        for tr in transforms:
            child = tr.child_frame_id.lstrip("/")
            if wanted is None or child in wanted:
                t, r = tr.transform.translation, tr.transform.rotation
                links.append((tr.header.frame_id.lstrip("/"), child,
                              stamp_seconds(tr.header.stamp), (t.x, t.y, t.z),
                              (r.w, r.x, r.y, r.z)))  # fmt: skip
        self.on_links(links, static)


def sample_from_state(state: Any) -> TorsoSample:
    """A torso sample from one LinkState of either bridge (ROS 1 xsens_mvn_ros_msgs, ROS 2
    xsens_mvn_msgs: the same fields): its stamp (s), pose (m; ROS's x, y, z, w quaternion
    reordered to w, x, y, z) and twist (the suit's velocity channel: m/s, rad/s)."""
    pose, tw = state.pose, state.twist
    r = pose.orientation
    return TorsoSample(
        stamp_seconds(state.header.stamp),
        np.array([pose.position.x, pose.position.y, pose.position.z]),
        np.array([r.w, r.x, r.y, r.z]),
        np.array([tw.linear.x, tw.linear.y, tw.linear.z]),
        np.array([tw.angular.x, tw.angular.y, tw.angular.z]),
    )


class LinkStatesTorso(NewestSample):
    """Torso samples from a bridge's LinkStateArray: the state whose ``header.frame_id`` names
    the torso (``skeleton_t8``, or ``t8``). The ROS 1 and ROS 2 subscribers hand every
    message's ``states`` to :meth:`on_states`."""

    def __init__(
        self, torso: str, clock: Callable[[], float], ros_now: Callable[[], float] | None = None
    ) -> None:
        super().__init__(ros_now)
        self.names = {torso.lower(), torso.lower().removeprefix("skeleton_")}
        self.clock = clock

    def on_states(self, states: Sequence[Any]) -> None:
        """Offer the torso's state of one message (the first that matches)."""
        for st in states:
            if st.header.frame_id.lstrip("/").lower() in self.names:
                self.offer(sample_from_state(st), self.clock())
                return


@dataclass
class NodeSetup:
    """A node's arm, mount, controller, live-loop settings and start posture."""

    arm: Any
    mount: Any
    controller: Any
    live: Any
    q0: FloatArray


def build_node(args: argparse.Namespace, say: Callable[[str], None] | None = None) -> NodeSetup:
    """The controller a node runs, from its options (``robot``, ``mount``, ``method``,
    ``config``, ``rate``, ``still_time``, ``timeout``, ``rehome_after``): the same builder as
    ``sracomp run``; the kernels are compiled if numba's cache lacks them (on two cores;
    ``say``, e.g. the node's logger, is told) and warmed at the start posture. Raises
    SracompError."""
    from sracomp.app.builder import build_live_controller
    from sracomp.compensation.controller import ControllerConfig
    from sracomp.errors import ConfigError
    from sracomp.io.configfile import load_toml, table_keys
    from sracomp.io.posture_cache import working_posture
    from sracomp.kinematics.arm import ArmModel
    from sracomp.kinematics.mount import Mount, MountConfig

    for name in ("rate", "still_time", "timeout", "rehome_after"):
        try:
            value = float(getattr(args, name))
        except (TypeError, ValueError):
            raise ConfigError(f"{name} must be a number, not {getattr(args, name)!r}") from None
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(f"{name} must be a finite number > 0, not {value!r}")
    for name in ("robot", "mount", "method", "config", "base_frame", "ee_frame"):
        if not isinstance(getattr(args, name), str):
            raise ConfigError(f"{name} must be a string, not {getattr(args, name)!r}")
    arm = ArmModel.load(args.robot, args.base_frame or None, args.ee_frame or None)
    mount = Mount.preset(args.mount)
    base, pinned = ControllerConfig(), frozenset[str]()
    if args.config:
        tables = load_toml(args.config, {"controller": ControllerConfig, "mount": MountConfig})
        base = tables.get("controller", base)
        if "mount" in tables:  # a calibration (sracomp calibrate) replaces the preset
            mount = tables["mount"].mount()
        pinned = table_keys(args.config, "controller")
    controller, live = build_live_controller(
        arm,
        mount,
        args.method,
        float(args.rate),
        base,
        pinned,
        still_time=float(args.still_time),
        timeout=float(args.timeout),
        rehome_after=float(args.rehome_after),
    )
    q0 = working_posture(arm, mount).q
    from sracomp.app.warm import warm_kernels

    warm_kernels(arm, say or (lambda _text: None), 2)
    controller.warm_up(q0)  # the kernels load before the first real step, not during it
    return NodeSetup(arm, mount, controller, live, q0)


def process_age() -> float:
    """Seconds since this process started (Linux: /proc), for start-up → first command."""
    import os

    with open("/proc/self/stat") as f:
        start_ticks = float(f.read().rsplit(")", 1)[1].split()[19])
    with open("/proc/uptime") as f:
        uptime = float(f.read().split()[0])
    return uptime - start_ticks / os.sysconf("SC_CLK_TCK")


def write_json(path: str, data: object) -> str | None:
    """``data`` as JSON in ``path``, atomically (:func:`sracomp.evaluation.runs.write_json`: a
    reader never sees half a file); None, or the one-line reason it could not be written
    (called as a process stops: it never raises)."""
    from pathlib import Path

    from sracomp.io.atomic import write_json as write_atomically

    try:
        write_atomically(Path(path), data)
    except OSError as exc:
        return f"cannot write {path}: {exc.strerror or exc}"
    return None


def write_joints_log(path: str, joint_names: Sequence[str], ticks: list[list[float]]) -> str | None:
    """A simulated driver's ``joints_log``: its joints at every tick, rows of
    ``time.monotonic`` (s) and the positions (rad) in ``joint_names``' order, as JSON (see
    :func:`write_json`)."""
    return write_json(path, {"joint_names": list(joint_names), "ticks": ticks})


def write_steps_log(path: str, summary: Any) -> str | None:
    """A node's ``steps_log``: the EE position held and each running step's times and torso
    sample (:attr:`~sracomp.app.loop.LiveSummary.step_log`), as JSON (see :func:`write_json`)."""
    return write_json(path, {"home_ee": summary.home_ee, "steps": summary.step_log})


def final_report(
    summary: Any, stamp_latencies: Sequence[float], first_command_age: float | None
) -> str:
    """A node's last line: ``sracomp summary: {json}`` — the loop's report plus the stamp →
    command latency p50 / p99 (ms, ROS clock) and the process start → first command time (s)."""
    import json

    out = dict(summary.report())
    lat = np.asarray(stamp_latencies, dtype=np.float64) * 1000.0
    out["stamp_to_command_p50_ms"] = round(float(np.percentile(lat, 50)), 3) if lat.size else None
    out["stamp_to_command_p99_ms"] = round(float(np.percentile(lat, 99)), 3) if lat.size else None
    out["first_command_s"] = None if first_command_age is None else round(first_command_age, 2)
    return f"sracomp summary: {json.dumps(out)}"


def status_values(
    info: dict[str, object], source: Any, joints: JointStateBuffer, latencies: Sequence[float]
) -> dict[str, object]:
    """The key/values of a node's ``diagnostic_msgs/DiagnosticStatus`` from the live loop's
    status ``info``, the torso source's and joint states' counters and the latest stamp →
    command latencies (s)."""
    lat = list(latencies)[-60:]
    recent = np.asarray(list(latencies)[-600:]) * 1000.0
    return {
        "state": info["state"],
        "samples": info["samples"],
        "commands": info["commands"],
        "controller": info["controller"],
        "latency_stamp_to_command_ms": f"{1000 * float(np.mean(lat)):.3f}" if lat else "",
        "latency_p50_ms": f"{np.percentile(recent, 50):.3f}" if recent.size else "",
        "latency_p99_ms": f"{np.percentile(recent, 99):.3f}" if recent.size else "",
        "stale_reaction_ms": (
            "" if info["stale_reaction_ms"] is None else f"{info['stale_reaction_ms']:.1f}"
        ),
        "ee_error_rms_mm": (
            "" if info.get("ee_error_rms_mm") is None else f"{info['ee_error_rms_mm']:.3f}"
        ),
        "torso_samples_dropped": source.dropped,
        "torso_samples_from_the_future": source.future,
        "joint_states_incomplete": joints.incomplete,
        "joint_states_stale": joints.stale,
    }

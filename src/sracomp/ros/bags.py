"""ROS 1 and ROS 2 bags (sqlite3 and MCAP) with ``rosbags``: no ROS installation needed.

Reading: the torso trajectory the Xsens bridge recorded, either from TF (``/tf`` transforms
``world`` → ``skeleton_t8``, both frame names selectable) or from ``/xsens/link_states``
(``xsens_mvn_ros_msgs/LinkStateArray``; the state whose ``header.frame_id`` names the torso
link, with its twist as the velocity). Writing: a run's commanded joint states, the simulated
EE pose and the true torso pose, so the run can be looked at in rviz, PlotJuggler or Foxglove.

Time stamps are ``header.stamp`` (ns), converted to seconds from the first sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sracomp.errors import SracompError, TrajectoryError
from sracomp.motion.trajectory import TorsoTrajectory, check_samples
from sracomp.ros.messages import (
    LINK_STATE,
    LINK_STATE_ARRAY,
    LINK_STATES_TOPIC,
    PACKAGE,
    TF_MESSAGE,
    TORSO_FRAME,
    WORLD_FRAME,
)
from sracomp.sim.kinematic import SimulationResult

BAG_SUFFIXES = (".bag", ".db3", ".mcap")


class BagError(SracompError):
    """A bag cannot be read or holds no usable torso data."""


def _rosbags() -> Any:
    try:
        import rosbags
    except ImportError:
        raise SracompError("bags need the rosbags package: pip install rosbags") from None
    import rosbags.highlevel
    import rosbags.typesys

    return rosbags


def typestore(ros2: bool) -> Any:
    """A rosbags type store (ROS 1 Noetic or ROS 2 Humble) with the bridge's messages added."""
    rb = _rosbags()
    ts_mod = rb.typesys
    store = ts_mod.get_typestore(ts_mod.Stores.ROS2_HUMBLE if ros2 else ts_mod.Stores.ROS1_NOETIC)
    extra: dict[str, Any] = {}
    extra.update(ts_mod.get_types_from_msg(LINK_STATE, f"{PACKAGE}/msg/LinkState"))
    extra.update(
        ts_mod.get_types_from_msg(
            LINK_STATE_ARRAY.replace("LinkState[]", f"{PACKAGE}/LinkState[]"),
            f"{PACKAGE}/msg/LinkStateArray",
        )
    )
    if "tf2_msgs/msg/TFMessage" not in store.types:
        extra.update(ts_mod.get_types_from_msg(TF_MESSAGE, "tf2_msgs/msg/TFMessage"))
    store.register(extra)
    return store


def bag_path(path: str | Path) -> tuple[Path, bool]:
    """The path rosbags opens (a ROS 2 bag is its folder) and whether it is ROS 2."""
    p = Path(path)
    if not p.exists():
        raise BagError(f"bag not found: {p}")
    if p.is_dir():
        if not (p / "metadata.yaml").exists():
            raise BagError(f"{p} is a folder without metadata.yaml: not a ROS 2 bag")
        return p, True
    if p.suffix in (".db3", ".mcap"):
        if not (p.parent / "metadata.yaml").exists():
            raise BagError(f"{p}: a ROS 2 bag file needs the metadata.yaml of its folder")
        return p.parent, True
    return p, False


@dataclass
class BagTorso:
    """A torso trajectory read from a bag and what the read saw."""

    trajectory: TorsoTrajectory
    source: str  # "tf" or "link_states"
    samples: int
    duplicates: int
    report: str


def _stamp(header: Any) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def read_bag_torso(
    path: str | Path,
    *,
    source: str = "auto",
    world_frame: str = WORLD_FRAME,
    torso_frame: str = TORSO_FRAME,
    link_states_topic: str = LINK_STATES_TOPIC,
) -> BagTorso:
    """The torso trajectory in a bag (see the module docstring).

    ``source`` is ``tf``, ``link_states`` or ``auto`` (TF when the bag has the transform,
    else link_states). ``torso_frame`` names the TF child frame and the link state's frame id
    (``skeleton_t8`` matches a link state called ``skeleton_t8`` or ``t8``).
    """
    if source not in ("auto", "tf", "link_states"):
        raise BagError(f"bag source must be auto, tf or link_states, not {source!r}")
    rb = _rosbags()
    open_path, ros2 = bag_path(path)
    store = typestore(ros2)
    short = torso_frame.removeprefix("skeleton_").lower()
    stamps: list[float] = []
    poses: list[tuple[float, ...]] = []
    twists: list[tuple[float, ...]] = []
    used = ""
    try:
        with rb.highlevel.AnyReader([open_path], default_typestore=store) as reader:
            topics = {c.topic: c for c in reader.connections}
            has_tf = any(t in topics for t in ("/tf", "/tf_static"))
            order = ["tf", "link_states"] if source == "auto" else [source]
            for kind in order:
                if kind == "tf" and has_tf:
                    conns = [c for c in reader.connections if c.topic in ("/tf", "/tf_static")]
                    for conn, _, raw in reader.messages(connections=conns):
                        msg = reader.deserialize(raw, conn.msgtype)
                        for tr in msg.transforms:
                            if (
                                tr.header.frame_id.lstrip("/") == world_frame
                                and tr.child_frame_id.lstrip("/") == torso_frame
                            ):
                                t, r = tr.transform.translation, tr.transform.rotation
                                stamps.append(_stamp(tr.header))
                                poses.append((t.x, t.y, t.z, r.w, r.x, r.y, r.z))
                elif kind == "link_states" and link_states_topic in topics:
                    conns = [c for c in reader.connections if c.topic == link_states_topic]
                    for conn, _, raw in reader.messages(connections=conns):
                        msg = reader.deserialize(raw, conn.msgtype)
                        for st in msg.states:
                            name = st.header.frame_id.lstrip("/").lower()
                            if name in (torso_frame.lower(), short):
                                p, r = st.pose.position, st.pose.orientation
                                v, w = st.twist.linear, st.twist.angular
                                stamps.append(_stamp(st.header))
                                poses.append((p.x, p.y, p.z, r.w, r.x, r.y, r.z))
                                twists.append((v.x, v.y, v.z, w.x, w.y, w.z))
                if stamps:
                    used = kind
                    break
    except SracompError:
        raise
    except Exception as exc:
        raise BagError(f"cannot read bag {path}: {type(exc).__name__}: {exc}") from None
    if not stamps:
        what = (
            "TF " + f"{world_frame} → {torso_frame}"
            if source != "link_states"
            else f"{link_states_topic} states named {torso_frame}"
        )
        raise BagError(f"{path}: no torso samples ({what}) in the bag")
    order_idx = np.argsort(np.array(stamps), kind="stable")
    t = np.array(stamps)[order_idx]
    pose = np.array(poses)[order_idx]
    keep = np.concatenate(([True], np.diff(t) > 0.0))  # repeated stamps: keep the first
    duplicates = int(np.count_nonzero(~keep))
    t, pose = t[keep], pose[keep]
    v = w = None
    if twists:
        tw = np.array(twists)[order_idx][keep]
        v, w = tw[:, :3], tw[:, 3:]
    if not np.all(np.isfinite(pose)):
        raise BagError(f"{path}: non-finite torso pose in the bag")
    problem = check_samples(t - t[0], pose[:, :3], pose[:, 3:])
    if problem is not None:
        i, why = problem
        raise BagError(f"{path}: torso sample {i} (stamp {t[i]:.3f} s): {why}")
    try:
        traj = TorsoTrajectory(
            t - t[0],
            pose[:, :3],
            pose[:, 3:],
            v,
            w,
            name=Path(path).stem,
            source=f"{path} ({used})",
            recorded=True,
        )
    except TrajectoryError as exc:
        raise BagError(f"{path}: {exc}") from None
    rate = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else math.nan
    report = (
        f"{path}: ROS {'2' if ros2 else '1'} bag, torso from {used} ({len(t)} samples, "
        f"{rate:.0f} Hz, {traj.duration:.1f} s; {duplicates} repeated stamps dropped)"
    )
    return BagTorso(traj, used, len(t), duplicates, report)


# ---------------------------------------------------------------------------------- writing


def _time(store: Any, seconds: float) -> Any:
    sec = math.floor(seconds)
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=int((seconds - sec) * 1e9))


def _writer(out: Path, ros2: bool, storage: str, store: Any) -> tuple[Any, Any]:
    """A rosbags writer for ``out`` (ROS 2 with ``storage`` mcap | sqlite3, else ROS 1) and
    the matching serializer (CDR or ROS 1)."""
    if ros2:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        return Writer(out, version=9, storage_plugin=plugin), store.serialize_cdr
    from rosbags.rosbag1 import Writer as Writer1

    return Writer1(out), store.serialize_ros1


def write_run_bag(
    out: str | Path,
    result: SimulationResult,
    *,
    world_frame: str = WORLD_FRAME,
    torso_frame: str = TORSO_FRAME,
    storage: str = "mcap",
    start: float = 0.0,
) -> Path:
    """Write a run as a bag: ROS 1 if ``out`` ends in ``.bag``, else a ROS 2 bag folder.

    Topics: ``/joint_states`` (sensor_msgs/JointState: q and the commanded q̇),
    ``/sracomp/ee_pose`` (geometry_msgs/PoseStamped, the simulated EE in ``world_frame``),
    ``/tf`` (``world_frame`` → ``torso_frame``, the true torso). ``start`` offsets the stamps (s).
    """
    _rosbags()
    out = Path(out)
    if out.exists():
        raise BagError(f"{out} exists; choose a new name (bags are never overwritten)")
    ros2 = out.suffix != ".bag"
    store = typestore(ros2)
    T = store.types
    header_cls, time_ns = T["std_msgs/msg/Header"], []
    msgs: list[tuple[str, str, int, Any]] = []
    names = list(result.joint_names)
    for i, t in enumerate(result.t):
        stamp = _time(store, start + float(t))
        ns = round((start + float(t)) * 1e9)
        time_ns.append(ns)
        header = (
            header_cls(seq=i, stamp=stamp, frame_id="")
            if not ros2
            else header_cls(stamp=stamp, frame_id="")
        )
        js = T["sensor_msgs/msg/JointState"](
            header=header,
            name=names,
            position=np.asarray(result.q[i], dtype=np.float64),
            velocity=np.asarray(result.qdot[i], dtype=np.float64),
            effort=np.zeros(0, dtype=np.float64),
        )
        msgs.append(("/joint_states", "sensor_msgs/msg/JointState", ns, js))
        p, q = result.ee_p[i], result.ee_q[i]
        hdr_w = (
            header_cls(seq=i, stamp=stamp, frame_id=world_frame)
            if not ros2
            else header_cls(stamp=stamp, frame_id=world_frame)
        )
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
        )
        msgs.append(
            (
                "/sracomp/ee_pose",
                "geometry_msgs/msg/PoseStamped",
                ns,
                T["geometry_msgs/msg/PoseStamped"](header=hdr_w, pose=pose),
            )
        )
        tp, tq = result.torso_p[i], result.torso_q[i]
        tf = T["geometry_msgs/msg/TransformStamped"](
            header=hdr_w,
            child_frame_id=torso_frame,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=tp[0], y=tp[1], z=tp[2]),
                rotation=T["geometry_msgs/msg/Quaternion"](x=tq[1], y=tq[2], z=tq[3], w=tq[0]),
            ),
        )
        msgs.append(
            ("/tf", "tf2_msgs/msg/TFMessage", ns, T["tf2_msgs/msg/TFMessage"](transforms=[tf]))
        )
    try:
        writer, serialize = _writer(out, ros2, storage, store)
        with writer:
            conns: dict[str, Any] = {}
            for topic, msgtype, ns, msg in msgs:
                if topic not in conns:
                    conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
                writer.write(conns[topic], ns, serialize(msg, msgtype))
    except Exception as exc:
        raise BagError(f"cannot write bag {out}: {type(exc).__name__}: {exc}") from None
    return out


def write_bridge_bag(
    out: str | Path,
    trajectory: TorsoTrajectory,
    *,
    rate: float = 120.0,
    kind: str = "tf",
    world_frame: str = WORLD_FRAME,
    torso_frame: str = TORSO_FRAME,
    storage: str = "mcap",
    start: float = 1000.0,
) -> Path:
    """A bag as the Xsens bridge would record it: the torso sampled at ``rate`` Hz on ``/tf``
    (``kind="tf"``) or in ``/xsens/link_states`` (``kind="link_states"``, with the twist).

    ROS 1 for ``.bag``, else a ROS 2 folder (``storage`` mcap or sqlite3). For tests and demos.
    """
    _rosbags()  # fail early with the install hint
    out = Path(out)
    ros2 = out.suffix != ".bag"
    store = typestore(ros2)
    T = store.types
    times = np.arange(0.0, trajectory.duration + 0.5 / rate, 1.0 / rate)
    p, q, v, w = trajectory.interpolate(trajectory.t[0] + times)
    header_cls = T["std_msgs/msg/Header"]

    def header(i: int, frame: str) -> Any:
        stamp = _time(store, start + float(times[i]))
        if ros2:
            return header_cls(stamp=stamp, frame_id=frame)
        return header_cls(seq=i, stamp=stamp, frame_id=frame)

    if kind == "tf":
        topic, msgtype = "/tf", "tf2_msgs/msg/TFMessage"
    elif kind == "link_states":
        topic, msgtype = LINK_STATES_TOPIC, f"{PACKAGE}/msg/LinkStateArray"
    else:
        raise BagError(f"kind must be tf or link_states, not {kind!r}")
    writer, serialize = _writer(out, ros2, storage, store)
    vec, quat = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    with writer:
        conn = writer.add_connection(topic, msgtype, typestore=store)
        for i in range(times.shape[0]):
            rot = quat(x=q[i, 1], y=q[i, 2], z=q[i, 3], w=q[i, 0])
            if kind == "tf":
                tr = T["geometry_msgs/msg/TransformStamped"](
                    header=header(i, world_frame),
                    child_frame_id=torso_frame,
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=vec(x=p[i, 0], y=p[i, 1], z=p[i, 2]), rotation=rot
                    ),
                )
                msg = T["tf2_msgs/msg/TFMessage"](transforms=[tr])
            else:
                state = T[f"{PACKAGE}/msg/LinkState"](
                    header=header(i, torso_frame),
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=p[i, 0], y=p[i, 1], z=p[i, 2]),
                        orientation=rot,
                    ),
                    twist=T["geometry_msgs/msg/Twist"](
                        linear=vec(x=v[i, 0], y=v[i, 1], z=v[i, 2]),
                        angular=vec(x=w[i, 0], y=w[i, 1], z=w[i, 2]),
                    ),
                    accel=T["geometry_msgs/msg/Accel"](
                        linear=vec(x=0.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)
                    ),
                )
                msg = T[f"{PACKAGE}/msg/LinkStateArray"](
                    header=header(i, world_frame), states=[state]
                )
            writer.write(conn, round((start + float(times[i])) * 1e9), serialize(msg, msgtype))
    return out

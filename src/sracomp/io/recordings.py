"""Recorded torso takes of every format, read into one :class:`TorsoTrajectory`: MVNX, CSV,
ROS bags, C3D markers, BVH. An adapter: each format's optional dependency is imported by its
reader only.

:class:`RecordingOptions`: what a format needs besides the file (typed; the command line's
options of the same names make one).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sracomp.errors import SracompError
from sracomp.io.ros_messages import LINK_STATES_TOPIC, TORSO_FRAME, WORLD_FRAME
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.sim.conditions import Conditions

RECORDING_SUFFIXES = (".mvnx", ".csv", ".c3d", ".bvh", ".bag", ".db3", ".mcap")


@dataclass(frozen=True)
class RecordingOptions:
    """What a format needs besides the file to find the torso (replay's and evaluate's options
    of the same names; None or the defaults: the format's own choice)."""

    bag_source: str = "auto"  # bags: auto | tf | link_states
    world_frame: str = WORLD_FRAME  # bags: TF parent frame
    torso_frame: str = TORSO_FRAME  # bags: TF child frame / link state name of the torso
    link_states_topic: str = LINK_STATES_TOPIC  # bags: the LinkStateArray topic
    markers: str | None = None  # C3D: comma-separated torso markers
    heading: float | None = None  # C3D: the subject's forward direction (deg about up)
    joint: str | None = None  # BVH: the joint used as the torso
    units: str | None = None  # C3D/BVH: m | cm | mm | in
    up: str | None = None  # C3D/BVH: y | z

    def __post_init__(self) -> None:
        if self.heading is not None and not math.isfinite(self.heading):
            raise SracompError(f"--heading must be a finite angle in degrees, got {self.heading}")

    @classmethod
    def of(cls, given: Any) -> RecordingOptions:
        """The options of an object with attributes of these names (parsed arguments), or of
        a mapping; missing or None ones keep their defaults."""
        if isinstance(given, RecordingOptions):
            return given
        get = given.get if isinstance(given, dict) else (lambda k: getattr(given, k, None))
        names = [f.name for f in dataclasses.fields(cls)]
        return cls(**{k: get(k) for k in names if get(k) is not None})


def load_recording(
    path: str, segment: str, options: RecordingOptions | Any = None
) -> tuple[TorsoTrajectory, str]:
    """A torso trajectory from an MVNX, CSV, bag, C3D or BVH recording, and a one-line report.
    Whatever the format, an implausible sample (a position beyond 1 km, time steps that look
    like milliseconds, see ``check_samples``) is refused naming its index and time.
    ``options``: :class:`RecordingOptions`, or parsed arguments that have them."""
    from sracomp.motion.trajectory import check_samples

    opts = RecordingOptions() if options is None else RecordingOptions.of(options)
    traj, report = _read_recording(path, segment, opts)
    problem = check_samples(traj.t, traj.p, traj.q)
    if problem is not None:
        i, why = problem
        raise SracompError(f"{path}: sample {i} (t = {traj.t[i]:.3f} s): {why}")
    return traj, report


def _read_recording(path: str, segment: str, args: RecordingOptions) -> tuple[object, str]:
    """The reader of ``path``'s format (see :func:`load_recording`)."""
    from sracomp.io.mvnx import read_torso
    from sracomp.io.torso_csv import read_torso_csv

    suffix = Path(path).suffix.lower()
    if Path(path).is_dir() and suffix in (".mvnx", ".csv", ".c3d", ".bvh"):
        raise SracompError(f"{path} is a folder, not a {suffix} file")
    if suffix in (".bag", ".db3", ".mcap") or Path(path).is_dir():
        from sracomp.io.bags import read_bag_torso

        bag = read_bag_torso(path, source=args.bag_source, world_frame=args.world_frame,
                             torso_frame=args.torso_frame,
                             link_states_topic=args.link_states_topic)  # fmt: skip
        return bag.trajectory, bag.report
    if suffix == ".mvnx":
        torso = read_torso(path, segment)
        skipped = ", ".join(f"{k} {v}" for k, v in torso.stats.skipped.items()) or "none"
        report = (
            f"{path}: MVNX v{torso.header.version}, {torso.header.frame_rate:g} Hz, "
            f"{torso.stats.normal} normal frames, calibration frames skipped: {skipped}; "
            f"segment {segment}"
        )
        note = torso.header.translation_note
        return torso.trajectory, report if note is None else f"{report}\n{note}"
    if suffix == ".csv":
        traj = read_torso_csv(path, segment)
        report = f"{path}: {len(traj.t)} samples over {traj.duration:.2f} s"
        return traj, report if "positions" not in traj.source else f"{report}; {traj.source}"
    if suffix == ".c3d":
        from sracomp.io.c3d_markers import read_c3d_torso

        markers = args.markers
        heading = args.heading
        mocap = read_c3d_torso(
            path,
            [m.strip() for m in markers.split(",") if m.strip()] if markers else None,
            units=args.units,
            up=args.up,
            heading=None if heading is None else math.radians(heading),
        )
        return mocap.trajectory, f"{path}: {mocap.report}"
    if suffix == ".bvh":
        from sracomp.io.bvh import read_bvh_torso

        bvh = read_bvh_torso(path, args.joint, units=args.units, up=args.up)
        return bvh.trajectory, f"{path}: {bvh.report}"
    raise SracompError(
        f"cannot replay {path}: expected a .mvnx, .csv, .c3d or .bvh file, a ROS 1 .bag or a "
        "ROS 2 bag"
    )


def recorded_conditions(traj: TorsoTrajectory) -> Conditions:
    """The conditions ``recorded``: the file's own samples at its own (median) rate, no added
    delay or noise, its velocities (if any) as recorded."""
    rate = float(1.0 / np.median(np.diff(traj.t)))
    return Conditions("recorded", 0.0, rate, 0.0, 0.0, 0.0,
                      suit_velocity=traj.has_v or traj.has_w, noise_vel=0.0,
                      noise_angvel_deg=0.0, velocity_lag=0.0)  # fmt: skip

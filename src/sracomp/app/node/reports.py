"""What a node reports, ROS 1 and ROS 2 alike: the commands' latency record, the DiagnosticArray
and its values, the calibration session, the logs and the last line.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sracomp.app.node.sources import JointStateBuffer, answers_a_sample
from sracomp.app.summary import Series
from sracomp.compensation.supervision import LoopState
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import FloatArray


class CommandRecord:
    """What a node's command publisher remembers (ROS 1 and ROS 2 alike): the last command,
    the stamp → publish latencies (s, the ROS clock ``ros_now``) of the commands that answer a
    sample, the process age at the first command (s)."""

    def __init__(self, ros_now: Callable[[], float]) -> None:
        self.ros_now = ros_now
        self.latencies = Series()  # s; constant memory over hours
        self.last: Any = None
        self.first_command_age: float | None = None

    def sent(self, cmd: Any) -> None:
        """Note one published command."""
        self.last = cmd
        if self.first_command_age is None:
            self.first_command_age = process_age()
        if answers_a_sample(cmd):
            self.latencies.append(self.ros_now() - cmd.t)


def diagnostic_array(classes: Sequence[type], info: dict[str, object],
                     values: dict[str, object]) -> Any:  # fmt: skip
    """The node's ``diagnostic_msgs/DiagnosticArray`` (ROS 1 or ROS 2: ``classes`` are that
    middleware's DiagnosticArray, DiagnosticStatus and KeyValue, which take the same fields):
    OK while the loop runs, WARN otherwise, the loop's state as message (its ``reason`` value
    says why: what homing waits for, why the arm is held), ``values`` as
    key/values (:func:`status_values`). The caller stamps and publishes it."""
    array_cls, status_cls, kv_cls = classes
    state = str(info["state"])
    level = status_cls.OK if state == LoopState.RUNNING else status_cls.WARN
    status = status_cls(
        level=level,
        name="sracomp compensation",
        message=state,
        hardware_id="sracomp",
        values=[kv_cls(key=k, value=str(v)) for k, v in values.items()],
    )
    return array_cls(status=[status])


class SessionRecorder:
    """A node's mount-calibration session (``session``: FILE.csv, the format ``sracomp
    calibrate`` reads): each valid torso sample with the joints at its arrival and, with a
    ``tracked`` EE marker (a function giving its latest position in m, or None while there is
    none), the tracker's columns. The live loop calls :meth:`on_sample`. ROS 1 and ROS 2
    alike; the writer's errors are one-line SracompErrors."""

    def __init__(self, path: str, joint_names: Sequence[str],
                 tracked: Callable[[], FloatArray | None] | None = None) -> None:  # fmt: skip
        from sracomp.io.session_csv import SessionWriter

        self.tracked = tracked
        self.writer = SessionWriter(path, joint_names, tracker=tracked is not None)

    def on_sample(self, sample: TorsoSample, q: FloatArray, arrival: float) -> None:
        """One torso sample, the joints at its arrival (rad), its arrival (s)."""
        marker = self.tracked() if self.tracked is not None else None
        self.writer.write(arrival, sample.p, sample.q, q, marker)

    def close(self) -> str:
        """Finish the file; the line a node logs."""
        rows = self.writer.rows
        return f"sracomp: calibration session, {rows} samples in {self.writer.close()}"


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


def write_steps_log(path: str, summary: Any) -> str | None:
    """A node's ``steps_log``: the EE position held and each running step's times and torso
    sample (:attr:`~sracomp.app.summary.LiveSummary.step_log`), as JSON (see :func:`write_json`)."""
    return write_json(path, {"home_ee": summary.home_ee, "steps": summary.step_log})


def final_report(
    summary: Any, stamp_latencies: Series, first_command_age: float | None
) -> str:
    """A node's last line: ``sracomp summary: {json}`` — the loop's report plus the stamp →
    command latency p50 / p99 (ms, ROS clock) and the process start → first command time (s)."""
    import json

    out = dict(summary.report())
    lat = stamp_latencies.newest() * 1000.0  # the newest WINDOW of them
    out["stamp_to_command_p50_ms"] = round(float(np.percentile(lat, 50)), 3) if lat.size else None
    out["stamp_to_command_p99_ms"] = round(float(np.percentile(lat, 99)), 3) if lat.size else None
    out["first_command_s"] = None if first_command_age is None else round(first_command_age, 2)
    return f"sracomp summary: {json.dumps(out)}"


def status_values(
    info: dict[str, object], source: Any, joints: JointStateBuffer, latencies: Series
) -> dict[str, object]:
    """The key/values of a node's ``diagnostic_msgs/DiagnosticStatus`` from the live loop's
    status ``info``, the torso source's and joint states' counters and the latest stamp →
    command latencies (s)."""
    lat = latencies.newest(60)  # constant work per status, however long the run
    recent = latencies.newest(600) * 1000.0
    return {
        "state": info["state"],
        "reason": info.get("reason", ""),
        "samples": info["samples"],
        "commands": info["commands"],
        "controller": info["controller"],
        "latency_stamp_to_command_ms": f"{1000 * float(np.mean(lat)):.3f}" if lat.size else "",
        "latency_p50_ms": f"{np.percentile(recent, 50):.3f}" if recent.size else "",
        "latency_p99_ms": f"{np.percentile(recent, 99):.3f}" if recent.size else "",
        "stale_reaction_ms": (
            "" if info["stale_reaction_ms"] is None else f"{info['stale_reaction_ms']:.1f}"
        ),
        "ee_error_rms_mm": (
            "" if info.get("ee_error_rms_mm") is None else f"{info['ee_error_rms_mm']:.3f}"
        ),
        "clearance_mm": (
            "" if info.get("clearance_mm") is None else f"{info['clearance_mm']:.1f}"
        ),
        "clearance_pair": info.get("clearance_pair", ""),
        "torso_samples_dropped": source.dropped,
        "torso_samples_from_the_future": source.future,
        "joint_states_incomplete": joints.incomplete,
        "joint_states_stale": joints.stale,
    }

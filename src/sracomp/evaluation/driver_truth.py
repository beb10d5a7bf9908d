"""Score a live run from a simulated driver's own joints: its ground truth.

A live node's EE error comes from the joints it reads back (``/joint_states``, milliseconds old)
and advances by the commands it sent; a simulated driver knows where its arm truly was. With
the node's ``steps_log`` (each running step's torso sample and its stamp, the EE position
held) and the driver's ``joints_log`` (the joints at every tick), :func:`driver_truth_errors`
gives the EE error of the driver's arm at each torso sample's own instant — the same
quantity ``sracomp run --simulate`` reports for the arm it integrates itself.
"""

from __future__ import annotations

import json
import time

import numpy as np

from sracomp.errors import SracompError
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial import FloatArray, quat_to_matrix


def driver_truth_errors(
    joints_log: str, steps_log: str, arm: ArmModel, mount: Mount, clock_offset: float | None = None
) -> FloatArray:
    """EE position errors (m, one per step whose stamp falls within the driver's ticks).

    At each step's torso stamp the driver's joints are interpolated between its ticks (it
    moves at a constant speed between them), the EE placed with the step's torso pose (Σ_I)
    and compared with the EE position the node held. The ticks are stamped with
    ``time.monotonic`` (one clock for every process of a machine), the torso samples with ROS
    time (the system clock): ``clock_offset`` (s, system − monotonic; default: now's) maps one
    onto the other."""
    try:
        with open(joints_log) as f:
            ticks = np.asarray(json.load(f)["ticks"], dtype=np.float64)
        with open(steps_log) as f:
            steps = json.load(f)
        home = steps["home_ee"]
        rows = steps["steps"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SracompError(f"cannot read the driver's or the node's log: {exc}") from None
    if home is None or not rows or ticks.ndim != 2 or ticks.shape[1] != 1 + arm.n:
        return np.zeros(0)
    offset = time.time() - time.monotonic() if clock_offset is None else clock_offset
    home = np.asarray(home, dtype=np.float64)
    ws = arm.workspace()
    errors = []
    for row in rows:
        t = row[2] - offset
        if not ticks[0, 0] <= t <= ticks[-1, 0]:
            continue
        q = np.array([np.interp(t, ticks[:, 0], ticks[:, 1 + j]) for j in range(arm.n)])
        arm.update_pose(q, ws)
        ee, _ = mount.ee_in_world(np.asarray(row[3:6]), quat_to_matrix(np.asarray(row[6:10])),
                                  ws.p, ws.rot)  # fmt: skip
        errors.append(float(np.linalg.norm(ee - home)))
    return np.asarray(errors)

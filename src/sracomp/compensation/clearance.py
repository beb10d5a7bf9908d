"""The clearance index of a run: the arm's distance from the wearer over the rows of its log,
per body part, with the controller's own kernels (:mod:`sracomp.compensation.keep_clear`).

The links the mount alone places (the base to ``joint_2`` on the Gen3 lite, with the end cap
about ``joint_2``'s origin, :mod:`sracomp.body.arm_shape`) are the mount's clearance, the
others the joints' — what the controller's dampers act on. Both are reported, apart. Where the
input measured the wearer's segments, their parts (:mod:`sracomp.body.measured`) replace the
standard body's guesses row by row.
"""

from __future__ import annotations

import numpy as np

from sracomp.body.arm_shape import LINK_RADIUS, ArmLink
from sracomp.body.clearance import NEAR, PartClearance
from sracomp.body.keep_clear import KeepClear
from sracomp.body.measured import MEASURED_PARTS
from sracomp.body.model import Capsule
from sracomp.compensation import state
from sracomp.compensation.keep_clear import (
    BodySlots,
    capsules_in_root,
    pair_clearances,
    set_guard,
)
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial import FloatArray, as_f8

#: Rows evaluated at once (bounds the pair table's memory: rows × links × capsules × 16 B).
CHUNK = 1024


def run_clearance(arm: ArmModel, mount: Mount, t: FloatArray, q: FloatArray,
                  body: list[Capsule], links: list[ArmLink], radius: float = LINK_RADIUS,
                  near: float = NEAR, measured: FloatArray | None = None,
                  series: dict[str, FloatArray] | None = None,
                  ) -> list[PartClearance]:  # fmt: skip
    """Per body part and kind of link (the joints', the mount's: ``mount_placed``), the
    clearance over the rows ``q`` (joints, rad) at times ``t`` (s) of a run, the body given in
    Σ_H (it rides on T8 with the arm), nearest first; ``measured`` ((rows, 8, 7), Σ_H, NaN
    where absent: :func:`~sracomp.body.measured.measured_capsules` per row): the parts the
    input measured, in place of the standard body's. Time below ``near`` (m) counts each row's
    span to the next. ``series``: filled with each part's clearance of the joints' links per
    row (m)."""
    keep = KeepClear(arm, mount, 0.0, body, links, radius)
    gd = state.guard(arm.n)
    set_guard(gd[0], arm, mount, keep)
    view = state.kernel_view(gd)[0]
    slots = BodySlots(state.kernel_view(gd), keep)
    q = as_f8(q)
    named = [*body, *(Capsule(n, part, np.zeros(3), np.zeros(3), 0.0)
                      for n, part, _ in MEASURED_PARTS)]  # fmt: skip
    rows, n_links, n_body = len(q), len(links), len(named)
    joints = np.full((rows, n_body), np.inf)
    placed = np.full((rows, n_body), np.inf)
    which = np.zeros((2, rows, n_body), dtype=np.int64)
    mount_placed = np.array([k.mount_placed for k in links], dtype=bool)
    still = np.zeros((len(MEASURED_PARTS), 6))
    for lo in range(0, rows, CHUNK):
        chunk = q[lo:lo + CHUNK]
        dist = np.empty((len(chunk), n_links, n_body))
        if measured is None:
            pair_clearances(view, chunk, dist)
        else:
            caps = capsules_in_root(arm, mount, measured[lo:lo + len(chunk)])
            for i in range(len(chunk)):  # the measured parts move: one row at a time
                slots.put(caps[i], still)
                pair_clearances(view, chunk[i:i + 1], dist[i:i + 1])
        for kind, table in ((0, joints), (1, placed)):
            d = np.where((mount_placed if kind else ~mount_placed)[None, :, None], dist, np.inf)
            which[kind, lo:lo + len(chunk)] = np.argmin(d, axis=1)
            table[lo:lo + len(chunk)] = np.min(d, axis=1)
    dt = np.diff(t, append=t[-1]) if len(t) else t
    out: list[PartClearance] = []
    for kind, table in ((0, joints), (1, placed)):
        for part in dict.fromkeys(c.part for c in named):
            if kind == 1 and part == "support":  # the mount's links sit on the support
                continue
            cols = [j for j, c in enumerate(named) if c.part == part]
            per_row = table[:, cols].min(axis=1)
            if not rows or not np.isfinite(per_row).any():
                continue
            if series is not None and kind == 0:
                series[part] = per_row
            i = int(np.argmin(per_row))
            j = cols[int(np.argmin(table[i, cols]))]
            out.append(PartClearance(part, kind == 1, float(per_row[i]),
                                     links[which[kind, i, j]].name, float(t[i]),
                                     float(np.sum(dt[per_row < near]))))  # fmt: skip
    return sorted(out, key=lambda c: c.distance)

"""The plausibility gate of the wearer's measured segments (issue 37; the brief's "a sample
that is implausible is never followed"): a sample whose segments the controller would keep
clear of is first judged against a fixed envelope, as the torso's pose is in the control step
(:func:`sracomp.compensation.step._plausible`).

Two checks, on each segment's origin in the torso frame Σ_H (m; the segments of
:data:`sracomp.motion.trajectory.BODY_SEGMENTS`):

* **where** — no farther from T8 than :data:`BODY_REACH` (fixed): the reach of the largest
  wearer the body model takes (2.5 m, ``--wearer-height``'s upper bound) from Winter's
  proportions (:mod:`sracomp.body.model`), with 10 % to spare. A segment beyond it is not the
  wearer's (a unit mix-up, another person's tracker, a solver glitch).
* **how fast** — no farther from its last accepted origin than :data:`BODY_GATE_SLACK` +
  v_max·h, where h counts in *arrival* time from the sample that origin was accepted with, and
  while a run of rejections lasts stays the one of its first rejected sample (the caller
  passes that arrival): rejections never widen the envelope. The dancer of
  ``../shared/fixtures/real`` moves her hands at up to 6.4 m/s relative to T8; the default
  v_max (``max_body_speed``) is 10 m/s.
* **the head's turn**, where measured (its orientation in Σ_H) — no more than
  :data:`HEAD_TURN_REACH` from the torso's, and no faster than :data:`MAX_HEAD_RATE` from its
  last accepted one, in the same arrival time.

A segment not measured (NaN) is not judged; its last accepted origin stays, with its arrival,
so a segment that comes back is judged against where it was, with the time since. Pure maths:
no I/O; numba kernels (:func:`gate_plausible`, :func:`gate_accept`) on the caller's arrays,
by hand because the control step judges eight segments each sample, where numpy's per-call
overhead cost ~30 µs.
"""

from __future__ import annotations

import math

import numpy as np

from sracomp.body.model import (
    C1_HEIGHT,
    C7_HEIGHT,
    FOREARM,
    SHOULDER_HEIGHT,
    SHOULDER_WIDTH,
    T8_HEIGHT,
    UPPER_ARM,
)
from sracomp.motion.trajectory import BODY_SEGMENTS
from sracomp.spatial import FloatArray, as_f8
from sracomp.spatial.kernels import njit

#: The tallest wearer the envelope admits (m; the body model's upper bound).
LARGEST_WEARER = 2.5
#: Slack of the speed check (m): the suit's segment noise and a sample's rounding.
BODY_GATE_SLACK = 0.03
#: The head's largest turn from the torso (rad): clinical norms for healthy adults give the
#: cervical spine about 80–90° of axial rotation and 50–90° of flexion or extension each way
#: (e.g. the range-of-motion tables of learnmuscles.com and boneandspine.com); 90° of rotation
#: with 80° of extension is a 114° turn; 130° leaves room for the upper thoracic spine.
HEAD_TURN_REACH = np.deg2rad(130.0)
#: The head's fastest turn relative to the torso (rad/s), an assumed bound: 10 rad/s turns the
#: head 90° in 0.16 s, faster than a voluntary turn; the slack is the torso gate's.
MAX_HEAD_RATE, HEAD_GATE_SLACK = 10.0, 0.05
_IDENTITY = np.eye(3)


def _reach(fraction_of_height: float) -> float:
    """A distance from T8 of the largest wearer (m), 10 % to spare."""
    return 1.1 * fraction_of_height * LARGEST_WEARER


_SHOULDER = float(np.hypot(SHOULDER_HEIGHT - T8_HEIGHT, 0.5 * SHOULDER_WIDTH))
#: The farthest each segment's origin lies from T8 (m, :data:`BODY_SEGMENTS` order): C7 and C1
#: with the head bent (their height above T8 as a radius), the shoulder joint (its height and
#: half the shoulder width), the elbow and the wrist at the end of the arm held straight out.
_ARM = (_SHOULDER, _SHOULDER + UPPER_ARM, _SHOULDER + UPPER_ARM + FOREARM)  # each side
BODY_REACH = np.array([_reach(x) for x in (C7_HEIGHT - T8_HEIGHT, C1_HEIGHT - T8_HEIGHT,
                                           *_ARM, *_ARM)])  # fmt: skip


class BodyGate:
    """The envelope of the measured segments (see the module docstring), on arrays of its own:
    :func:`gate_plausible` and :func:`gate_accept`, the kernels the controller's step calls on
    its preallocated record (:func:`sracomp.compensation.state.body_state`).

    Args:
        max_speed: v_max (m/s): the fastest a segment moves relative to T8.
    """

    def __init__(self, max_speed: float) -> None:
        self.max_speed = float(max_speed)
        n = len(BODY_SEGMENTS)
        self._ref = np.zeros((n, 3))
        self._ref_a = np.zeros(n)
        self._has_ref = np.zeros(n, dtype=np.int64)
        self._head = np.eye(3)
        self._head_seen = np.zeros(2)  # the accepted head's arrival, and 1 once there is one

    def reset(self) -> None:
        """Forget every accepted origin and head orientation (at homing)."""
        self._has_ref[:] = 0
        self._head_seen[1] = 0.0

    def plausible(self, local: FloatArray, r_head: FloatArray | None, arrival: float) -> bool:
        """:func:`gate_plausible` against this gate's references: ``local`` ((8, 3) origins in
        Σ_H, m; NaN rows: not measured), ``r_head`` (3×3 in Σ_H; None: not measured),
        ``arrival`` (s)."""
        return bool(gate_plausible(self._ref, self._ref_a, self._has_ref, self._head,
                                   self._head_seen, self.max_speed, as_f8(local),
                                   _IDENTITY if r_head is None else as_f8(r_head),
                                   r_head is not None, float(arrival)))  # fmt: skip

    def accept(self, local: FloatArray, r_head: FloatArray | None, arrival: float) -> None:
        """The sample whose segments ``local`` and head ``r_head`` (as :meth:`plausible`'s)
        arrived at ``arrival`` (s) was followed: :func:`gate_accept`."""
        gate_accept(self._ref, self._ref_a, self._has_ref, self._head, self._head_seen,
                    as_f8(local), _IDENTITY if r_head is None else as_f8(r_head),
                    r_head is not None, float(arrival))  # fmt: skip


@njit
def _turn(r_a, r_b):
    """The angle (rad) of R_aᵀ R_b, π when either is not finite (beyond every reach)."""
    tr = 0.0
    for i in range(3):
        for j in range(3):
            tr += r_a[i, j] * r_b[i, j]
    if not math.isfinite(tr):
        return math.pi
    return math.acos(min(1.0, max(-1.0, 0.5 * (tr - 1.0))))


@njit
def gate_plausible(ref, ref_a, has_ref, head, head_seen, max_speed, local, r_head, has_head,
                   arrival):  # fmt: skip
    """True when every measured segment of ``local`` ((8, 3) origins in Σ_H, m; a row with a
    NaN: not measured; an infinite one is refused) is within :data:`BODY_REACH` of T8 and, if
    it has an accepted origin (``ref``, arrived at ``ref_a`` s, where ``has_ref``), within
    ``BODY_GATE_SLACK + max_speed · (arrival − its arrival)`` of it; and, when ``has_head``, the
    head's orientation ``r_head`` (3×3 in Σ_H) within :data:`HEAD_TURN_REACH` of the torso's
    and within ``HEAD_GATE_SLACK + MAX_HEAD_RATE · (arrival − head_seen[0])`` of the last
    accepted one ``head`` (if ``head_seen[1]``). ``arrival`` (s): the sample's arrival, or,
    during a run of rejections, its first sample's."""
    if has_head:
        if _turn(_IDENTITY, r_head) > HEAD_TURN_REACH:
            return False
        if head_seen[1] != 0.0:
            allowed = HEAD_GATE_SLACK + MAX_HEAD_RATE * max(arrival - head_seen[0], 0.0)
            if _turn(head, r_head) > allowed:
                return False
    for i in range(local.shape[0]):
        x, y, z = local[i, 0], local[i, 1], local[i, 2]
        if math.isnan(x) or math.isnan(y) or math.isnan(z):
            continue  # not measured
        d2 = x * x + y * y + z * z
        if not d2 <= BODY_REACH[i] * BODY_REACH[i]:
            return False
        if has_ref[i]:
            dx, dy, dz = x - ref[i, 0], y - ref[i, 1], z - ref[i, 2]
            allowed = BODY_GATE_SLACK + max_speed * max(arrival - ref_a[i], 0.0)
            if not dx * dx + dy * dy + dz * dz <= allowed * allowed:
                return False
    return True


@njit
def gate_accept(ref, ref_a, has_ref, head, head_seen, local, r_head, has_head, arrival):
    """The sample whose segments ``local`` and head ``r_head`` (as :func:`gate_plausible`'s)
    arrived at ``arrival`` (s) was followed: its measured (finite) origins and, when
    ``has_head``, its head orientation become the references, with that arrival."""
    if has_head:
        for i in range(3):
            for j in range(3):
                head[i, j] = r_head[i, j]
        head_seen[0], head_seen[1] = arrival, 1.0
    for i in range(local.shape[0]):
        if math.isfinite(local[i, 0]) and math.isfinite(local[i, 1]) and \
                math.isfinite(local[i, 2]):
            ref[i, 0], ref[i, 1], ref[i, 2] = local[i, 0], local[i, 1], local[i, 2]
            ref_a[i] = arrival
            has_ref[i] = 1

"""Torso samples and torso trajectories.

A :class:`TorsoSample` is what a pose source (sensor model, MVNX file, MVN stream, ROS) hands to
the controller; a :class:`TorsoTrajectory` is a whole recorded or generated motion. Positions of
the torso frame Σ_H in the world Σ_I (m, Z up), orientations as quaternions ``(w, x, y, z)``,
velocities in Σ_I (m/s, rad/s), time in s. Where the source measures them, both also carry the
wearer's other segments the arm must keep clear of (:data:`BODY_SEGMENTS`: their origins in
Σ_I, m, and the head's orientation), which the controller turns into the wearer's body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.errors import TrajectoryError
from sracomp.spatial import FloatArray, matrix_to_quat, quat_multiply, quat_normalize

#: The wearer's segments a sample may carry besides the torso, in this order (Xsens MVN's
#: names; a segment's origin is its proximal joint: the neck's at C7, the head's at C1, an
#: upper arm's at the shoulder, a forearm's at the elbow, a hand's at the wrist).
BODY_SEGMENTS = ("Neck", "Head", "RightUpperArm", "RightForeArm", "RightHand", "LeftUpperArm",
                 "LeftForeArm", "LeftHand")  # fmt: skip


@dataclass(slots=True)
class TorsoSample:
    """One torso pose measurement.

    Attributes:
        t: time stamp of the measurement (s).
        p: torso position in Σ_I (m).
        q: torso orientation ``(w, x, y, z)``, Σ_H in Σ_I.
        v: torso linear velocity in Σ_I (m/s), when the source provides it.
        w: torso angular velocity in Σ_I (rad/s), when the source provides it.
        segments: the origins of :data:`BODY_SEGMENTS` in Σ_I ((8, 3), m; a row of NaN for a
            segment not measured), when the source measures the body.
        head_q: the head segment's orientation ``(w, x, y, z)`` in Σ_I, when measured.
    """

    t: float
    p: FloatArray
    q: FloatArray
    v: FloatArray | None = None
    w: FloatArray | None = None
    segments: FloatArray | None = None
    head_q: FloatArray | None = None

    def is_valid(self) -> bool:
        """Finite time and pose, a quaternion of norm within 1 % of one, finite velocities."""
        if not np.isfinite(self.t):
            return False
        p, q = self.p, self.q
        if p.shape != (3,) or q.shape != (4,):
            return False
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            return False
        n2 = float(q @ q)
        if not 0.98 < n2 < 1.02:
            return False
        for extra in (self.v, self.w):
            if extra is not None and (extra.shape != (3,) or not np.all(np.isfinite(extra))):
                return False
        return True


#: Positions farther than this from the world origin (m) are not a person's torso.
MAX_POSITION = 1000.0
#: Quaternion norms farther than this from 1 are not a rotation (unit-quaternion data rounded
#: to 4 decimals is off by ~1e-4; a near-zero or doubled quaternion is a fault).
QUAT_NORM_TOLERANCE = 0.05


def check_samples(t: FloatArray, p: FloatArray, q: FloatArray) -> tuple[int, str] | None:
    """The first implausible sample of a recording, as (row index, why), or None: a position
    beyond :data:`MAX_POSITION` m, a quaternion (w, x, y, z) whose norm is off by more than
    :data:`QUAT_NORM_TOLERANCE`, or time steps (s) that look like milliseconds (median
    > 1 s with at least 10 samples: a 60 Hz recording in ms has steps of 16.7)."""
    far = np.flatnonzero(np.any(np.abs(p) > MAX_POSITION, axis=1))
    if len(far):
        i = int(far[0])
        return i, f"torso position {np.round(p[i], 3).tolist()} m is not plausible (|x| > 1 km)"
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(np.abs(norm - 1.0) > QUAT_NORM_TOLERANCE)
    if len(bad):
        i = int(bad[0])
        return i, f"quaternion norm {norm[i]:.3g} is not 1 (a rotation's quaternion is unit)"
    if len(t) >= 10:
        step = float(np.median(np.diff(t)))
        if step > 1.0:
            return 1, (
                f"time steps of {step:g} look like milliseconds, not seconds: the t column "
                "must be in seconds"
            )
    return None


def mean_sample(samples: list[TorsoSample]) -> TorsoSample:
    """Average of torso samples: mean position, normalised sign-aligned mean quaternion.

    Time stamp and velocity of the last sample. For a user standing still the orientations are
    within a degree of each other, where the normalised mean equals the rotation average to
    well below the noise.
    """
    p = np.mean([s.p for s in samples], axis=0)
    last = samples[-1]
    return TorsoSample(last.t, p, mean_quaternion(np.array([s.q for s in samples])), last.v,
                       last.w)  # fmt: skip


def mean_quaternion(q: FloatArray) -> FloatArray:
    """The normalised mean of quaternions ``q`` (N, 4; w, x, y, z), each sign-aligned with the
    last first (q and −q are one rotation)."""
    aligned = np.where((q @ q[-1] >= 0.0)[:, None], q, -q)
    return quat_normalize(aligned.mean(axis=0))


def _unit_quats(q: FloatArray) -> FloatArray:
    """Normalise rows and make consecutive quaternions sign-continuous (for interpolation)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    flips = np.cumsum(np.sum(q[1:] * q[:-1], axis=1) < 0.0) % 2
    q[1:][flips == 1] *= -1.0
    return q


class TorsoTrajectory:
    """A torso motion sampled at times ``t`` (strictly increasing).

    Args:
        t: (N,) times (s).
        p: (N, 3) positions in Σ_I (m).
        q: (N, 4) orientations ``(w, x, y, z)``.
        v: optional (N, 3) linear velocities (m/s); estimated by central differences if absent.
        w: optional (N, 3) angular velocities in Σ_I (rad/s); estimated if absent.
        name: label used in outputs.
        source: where the trajectory came from (file path or preset description).

    Raises:
        TrajectoryError: on shape mismatches, non-finite values, non-increasing time, zero-norm
            quaternions.
    """

    def __init__(
        self,
        t: FloatArray,
        p: FloatArray,
        q: FloatArray,
        v: FloatArray | None = None,
        w: FloatArray | None = None,
        *,
        name: str = "trajectory",
        source: str = "",
        recorded: bool = False,
    ) -> None:
        t = np.asarray(t, dtype=np.float64)
        p = np.asarray(p, dtype=np.float64)
        q = np.asarray(q, dtype=np.float64)
        where = f"{name}{f' ({source})' if source else ''}"
        n = t.shape[0] if t.ndim == 1 else -1
        if n < 2:
            raise TrajectoryError(f"{where}: need a 1-D time vector with at least 2 samples")
        if p.shape != (n, 3) or q.shape != (n, 4):
            raise TrajectoryError(f"{where}: positions must be ({n}, 3) and quaternions ({n}, 4)")
        for label, arr in (("time", t), ("position", p), ("orientation", q)):
            bad = ~np.isfinite(arr) if arr.ndim == 1 else ~np.all(np.isfinite(arr), axis=1)
            if np.any(bad):
                i = int(np.argmax(bad))
                raise TrajectoryError(f"{where}: non-finite {label} at sample {i} (t={t[i]!r})")
        dt = np.diff(t)
        if np.any(dt <= 0.0):
            i = int(np.argmax(dt <= 0.0)) + 1
            raise TrajectoryError(
                f"{where}: time is not strictly increasing at sample {i} ({t[i - 1]} -> {t[i]})"
            )
        norms = np.linalg.norm(q, axis=1)
        if np.any(norms < 1e-6):
            i = int(np.argmax(norms < 1e-6))
            raise TrajectoryError(f"{where}: zero-norm quaternion at sample {i}")
        self.t = t
        self.p = p
        self.q = _unit_quats(q)
        self.v = np.gradient(p, t, axis=0) if v is None else np.asarray(v, dtype=np.float64)
        self.w = self._angular_velocity() if w is None else np.asarray(w, dtype=np.float64)
        for label, arr in (("velocity", self.v), ("angular velocity", self.w)):
            if arr.shape != (n, 3) or not np.all(np.isfinite(arr)):
                raise TrajectoryError(f"{where}: {label} must be finite and ({n}, 3)")
        self.name = name
        self.source = source
        # Whether the velocities are measurements a sensor would stream: a generated motion's
        # are its truth (True); a recording's only where the file carried them.
        self.has_v = not recorded or v is not None
        self.has_w = not recorded or w is not None
        #: A recording (a file, a stream), not a generated motion (a preset).
        self.recorded = recorded
        #: The wearer's other segments (:data:`BODY_SEGMENTS`; (N, 8, 3) origins in Σ_I, m,
        #: NaN where not measured) and the head's orientation ((N, 4), w, x, y, z), when the
        #: source measured them (:meth:`with_body`).
        self.segments: FloatArray | None = None
        self.head_q: FloatArray | None = None

    def with_body(self, segments: FloatArray, head_q: FloatArray | None = None) -> TorsoTrajectory:
        """This trajectory carrying the wearer's segments (see :attr:`segments`); returns self.

        Raises:
            TrajectoryError: wrong shapes, or a measured segment that is not finite throughout.
        """
        n, k = len(self.t), len(BODY_SEGMENTS)
        seg = np.asarray(segments, dtype=np.float64)
        if seg.shape != (n, k, 3):
            raise TrajectoryError(f"{self.name}: body segments must be ({n}, {k}, 3)")
        measured = np.any(np.isfinite(seg), axis=(0, 2))
        partial = measured & ~np.all(np.isfinite(seg), axis=(0, 2))
        if np.any(partial):
            name = BODY_SEGMENTS[int(np.argmax(partial))]
            raise TrajectoryError(f"{self.name}: segment {name} is not finite in every sample")
        self.segments = seg
        if head_q is not None:
            hq = np.asarray(head_q, dtype=np.float64)
            if hq.shape != (n, 4) or not np.all(np.isfinite(hq)):
                raise TrajectoryError(f"{self.name}: the head's orientation must be ({n}, 4)")
            self.head_q = _unit_quats(hq)
        return self

    def body_at(self, times: FloatArray) -> tuple[FloatArray | None, FloatArray | None]:
        """The segments' origins ((M, 8, 3), m, Σ_I) and the head's orientation ((M, 4)) at
        ``times`` (linear and normalised linear interpolation, clamped to the ends), or None
        for what the trajectory does not carry."""
        if self.segments is None:
            return None, None
        idx, a = self._bracket(np.atleast_1d(np.asarray(times, dtype=np.float64)))
        seg = (self.segments[idx] * (1.0 - a)[:, None, None]
               + self.segments[idx + 1] * a[:, None, None])  # fmt: skip
        if self.head_q is None:
            return seg, None
        hq = self.head_q[idx] * (1.0 - a)[:, None] + self.head_q[idx + 1] * a[:, None]
        return seg, hq / np.linalg.norm(hq, axis=1, keepdims=True)

    @property
    def duration(self) -> float:
        """Length of the trajectory (s)."""
        return float(self.t[-1] - self.t[0])

    def _angular_velocity(self) -> FloatArray:
        # ω (world) = 2 q̇ ⊗ q*, with q̇ by central differences of the sign-continuous quaternions.
        qd = np.gradient(self.q, self.t, axis=0)
        w, x, y, z = self.q.T
        dw, dx, dy, dz = qd.T
        return 2.0 * np.stack(
            (
                -dw * x + dx * w - dy * z + dz * y,
                -dw * y + dx * z + dy * w - dz * x,
                -dw * z - dx * y + dy * x + dz * w,
            ),
            axis=1,
        )

    def interpolate(self, times: FloatArray) -> tuple[FloatArray, ...]:
        """Pose and velocities at ``times`` (clamped to the ends: the user stands still outside).

        Linear interpolation for positions and velocities, normalised linear interpolation of the
        (sign-continuous) quaternions, which differs from slerp by < 1e-4 rad between samples
        a few degrees apart. Returns ``(p, q, v, w)`` with shapes (M, 3), (M, 4), (M, 3), (M, 3).
        """
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        idx, frac = self._bracket(times)
        a = frac[:, None]

        def lerp(arr: FloatArray) -> FloatArray:
            return arr[idx] * (1.0 - a) + arr[idx + 1] * a

        q = lerp(self.q)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        q[q[:, 0] < 0.0] *= -1.0
        outside = (times < self.t[0]) | (times > self.t[-1])
        v, w = lerp(self.v), lerp(self.w)
        v[outside] = 0.0
        w[outside] = 0.0
        return lerp(self.p), q, v, w

    def _bracket(self, times: FloatArray) -> tuple[np.ndarray, FloatArray]:
        """For each of ``times`` (s; clamped to the ends) the sample it follows and how far
        towards the next one it lies (0–1): the linear interpolation's weights."""
        tc = np.clip(times, self.t[0], self.t[-1])
        idx = np.clip(np.searchsorted(self.t, tc, side="right") - 1, 0, len(self.t) - 2)
        return idx, (tc - self.t[idx]) / (self.t[idx + 1] - self.t[idx])

    def sample(self, t: float) -> TorsoSample:
        """The true torso pose and velocity (and body, where carried) at time ``t`` as a
        :class:`TorsoSample`."""
        p, q, v, w = self.interpolate(np.array([t]))
        seg, hq = self.body_at(np.array([t]))
        return TorsoSample(float(t), p[0], q[0], v[0], w[0], None if seg is None else seg[0],
                           None if hq is None else hq[0])  # fmt: skip

    def in_world(
        self, rot: FloatArray, offset: FloatArray | None = None, *, name: str | None = None
    ) -> TorsoTrajectory:
        """The same motion seen from another world frame Σ_I' with ``x' = rot @ x + offset``.

        Positions map as points, velocities and angular velocities as vectors (``rot @ v``),
        orientations as ``q' = q_rot ⊗ q`` (quaternions w, x, y, z).
        """
        rot = np.asarray(rot, dtype=np.float64)
        o = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        q_rot = matrix_to_quat(rot)
        q = quat_multiply(q_rot, self.q.T).T
        out = TorsoTrajectory(
            self.t.copy(),
            self.p @ rot.T + o,
            q,
            self.v @ rot.T,
            self.w @ rot.T,
            name=self.name if name is None else name,
            source=self.source,
        )._measured_as(self)
        if self.segments is not None:
            hq = None if self.head_q is None else quat_multiply(q_rot, self.head_q.T).T
            out.with_body(self.segments @ rot.T + o, hq)
        return out

    def from_time(self, t0: float) -> TorsoTrajectory:
        """The samples at ``t ≥ t0`` (s, on this trajectory's clock), re-timed to start at 0.

        Raises:
            TrajectoryError: if fewer than two samples remain.
        """
        keep = self.t >= t0 - 1e-9
        if np.count_nonzero(keep) < 2:
            raise TrajectoryError(
                f"{self.name}: nothing to replay from t = {t0:g} s "
                f"(the recording ends at {self.t[-1]:g} s)"
            )
        out = TorsoTrajectory(
            self.t[keep] - self.t[keep][0],
            self.p[keep],
            self.q[keep],
            self.v[keep],
            self.w[keep],
            name=self.name,
            source=self.source,
        )._measured_as(self)
        if self.segments is not None:
            out.with_body(self.segments[keep], None if self.head_q is None else self.head_q[keep])
        return out

    def _measured_as(self, other: TorsoTrajectory) -> TorsoTrajectory:
        """This trajectory with ``other``'s record of which velocities were measured (and
        whether it is a recording)."""
        self.has_v, self.has_w = other.has_v, other.has_w
        self.recorded = other.recorded
        return self

    def __repr__(self) -> str:
        return (
            f"TorsoTrajectory(name={self.name!r}, samples={len(self.t)}, "
            f"duration={self.duration:.2f} s)"
        )

"""Sensor model: how the controller sees the torso (rate, latency, noise).

The Xsens MVN suit streams poses at 60 Hz; each sample describes the body ``latency`` seconds
before it reaches the controller and carries measurement noise. Sample k arrives at
``k / rate`` and holds the pose at ``k / rate − latency`` (the user stood still before t = 0),
with white Gaussian noise of standard deviation ``noise_pos`` (m, per axis) on the position and a
random rotation of standard deviation ``noise_rot`` (rad, per axis of its rotation vector)
applied in Σ_I to the orientation. Seeded, so runs are reproducible.

Beyond white noise (all off by default; the ``suit`` condition set turns them on, with their
sources in :mod:`sracomp.sim.conditions`):

* the suit's **velocity channel** (``velocity``): what the MVN stream's types 21 and 22 carry,
  the fusion filter's linear and angular velocity of the segment in Σ_I — modelled as the true
  velocity ``velocity_lag`` seconds before the measured instant plus white noise
  (``noise_vel`` m/s, ``noise_angvel`` rad/s per axis);
* slow **position drift**: a random walk of ``drift`` m/√s per axis;
* **re-anchoring jumps**: at Poisson instants (``jump_rate`` per second) the position steps by
  ``jump_size`` m in a random direction and stays offset (the contact model moved its anchor);
* **packet loss**: each sample is lost with probability ``loss``;
* **latency jitter**: each sample arrives an extra exponentially distributed delay of mean
  ``jitter`` s late (kept in order).

These draw from their own random stream, so turning one on leaves the white noise of the same
seed unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sracomp.errors import ConfigError
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.spatial import FloatArray, quat_multiply
from sracomp.spatial.kernels import quat_log

#: Least spacing of two arrivals (s): a receiver reads datagrams one after the other.
RECEIVE_GAP = 1e-4


class Sampler(Protocol):
    """What a simulation needs from its sensing: the rate, the nominal arrival instants and
    the samples of a trajectory with their arrival times (:class:`SensorModel` is one)."""

    @property
    def rate(self) -> float:
        """Nominal sample (and control) rate (Hz)."""
        ...

    def arrival_times(self, duration: float) -> FloatArray:
        """The nominal arrival instants within ``[0, duration]`` (s)."""
        ...

    def observe(self, traj: TorsoTrajectory) -> tuple[list[TorsoSample], FloatArray]:
        """The samples that reach the controller and their arrival times (s)."""
        ...


#: What a sensor model may be asked for (upper bounds, SI units; all >= 0): far beyond any suit
#: or tracker, and small enough that no simulation hangs on them (a jitter of 10⁶ s, a jump
#: rate of 10⁶ /s did). latency s, noise_pos m, noise_rot rad, noise_vel m/s, noise_angvel
#: rad/s, velocity_lag s, drift m/√s, jump_rate 1/s, jump_size m, jitter s.
SENSOR_RANGES = {
    "latency": 1.0, "noise_pos": 0.1, "noise_rot": 0.5, "noise_vel": 1.0, "noise_angvel": 1.0,
    "velocity_lag": 0.5, "drift": 0.1, "jump_rate": 10.0, "jump_size": 1.0, "jitter": 1.0,
}  # fmt: skip


@dataclass(frozen=True)
class SensorModel:
    """Sampling of a torso trajectory as the controller receives it.

    Attributes:
        rate: sample rate (Hz).
        latency: age of a sample when it arrives (s).
        noise_pos: position noise standard deviation (m).
        noise_rot: orientation noise standard deviation (rad).
        true_velocity: attach the true torso velocity to each sample — the mean linear and
            angular velocity over the control period that starts at the measured instant, i.e.
            exactly the constant velocity a command held for that period must cancel. The
            oracle baseline uses it; a real sensor does not have it.
        velocity: attach the suit's velocity channel (types 21/22) to each sample.
        noise_vel, noise_angvel: its noise standard deviations (m/s, rad/s per axis).
        velocity_lag: its lag behind the measured pose (s).
        drift: position random walk (m/√s per axis).
        jump_rate, jump_size: re-anchoring jumps per second and their size (m).
        loss: probability that a sample is lost.
        jitter: mean extra arrival delay (s, exponential).
        seed: seed of the noise generator.
    """

    rate: float = 60.0
    latency: float = 0.030
    noise_pos: float = 0.001
    noise_rot: float = float(np.deg2rad(0.2))
    true_velocity: bool = False
    velocity: bool = False
    noise_vel: float = 0.0
    noise_angvel: float = 0.0
    velocity_lag: float = 0.0
    drift: float = 0.0
    jump_rate: float = 0.0
    jump_size: float = 0.0
    loss: float = 0.0
    jitter: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.rate > 0.0:
            raise ConfigError(f"sensor rate must be > 0 Hz, got {self.rate}")
        for name, top in SENSOR_RANGES.items():
            value = getattr(self, name)
            if not (0.0 <= value <= top):
                raise ConfigError(f"sensor {name} must be in [0, {top:g}], got {value}")
        if not 0.0 <= self.loss < 1.0:
            raise ConfigError(f"sensor loss must be a probability in [0, 1), got {self.loss}")
        if self.velocity and self.true_velocity:
            raise ConfigError("a sensor carries either the suit's velocity or the true one")

    @classmethod
    def exact(cls, rate: float) -> SensorModel:
        """Noise-free, delay-free sampling at ``rate`` (Hz) with the true velocity over each
        period (the oracle's sensing)."""
        return cls(rate=rate, latency=0.0, noise_pos=0.0, noise_rot=0.0, true_velocity=True)

    @property
    def irregular(self) -> bool:
        """True when samples may be lost or arrive late (arrivals off the k / rate grid)."""
        return self.loss > 0.0 or self.jitter > 0.0

    def observe(self, traj: TorsoTrajectory) -> tuple[list[TorsoSample], FloatArray]:
        """The samples of ``traj`` that reach the controller and their arrival times (s):
        :meth:`measure` at the nominal arrivals ``k / rate``, minus the lost samples, each late
        by its jitter."""
        nominal = self.arrival_times(traj.duration)
        samples = self.measure(traj, nominal)
        if not self.irregular:
            return samples, nominal
        rng = np.random.default_rng([self.seed, 2])
        kept = rng.random(nominal.shape[0]) >= self.loss
        kept[0] = True  # the stream has started
        late = rng.exponential(self.jitter, nominal.shape[0]) if self.jitter > 0 else 0.0
        arrivals = (nominal + late)[kept]
        # UDP on one link keeps its order, and datagrams are read one after the other: a sample
        # overtaken by its predecessor's delay arrives just after it (RECEIVE_GAP s)
        for k in range(1, arrivals.shape[0]):
            arrivals[k] = max(arrivals[k], arrivals[k - 1] + RECEIVE_GAP)
        return [s for s, k in zip(samples, kept, strict=True) if k], arrivals

    def arrival_times(self, duration: float) -> FloatArray:
        """Arrival times ``k / rate`` of the samples within ``[0, duration]`` (s)."""
        return np.arange(0.0, duration + 1e-9, 1.0 / self.rate)

    def measure(self, traj: TorsoTrajectory, arrivals: FloatArray) -> list[TorsoSample]:
        """The samples that arrive at ``arrivals`` (s), in order."""
        t_meas = traj.t[0] + arrivals - self.latency
        p, q, v, w = traj.interpolate(t_meas)
        p_true = p  # the noise and errors below make new arrays
        if self.true_velocity:
            period = 1.0 / self.rate
            p1, q1, _, _ = traj.interpolate(t_meas + period)
            v = (p1 - p) / period
            turn = quat_multiply(q1.T, (q * [1, -1, -1, -1]).T).T  # q1 ⊗ q*, world frame
            w = np.empty((turn.shape[0], 3))
            for k in range(turn.shape[0]):
                quat_log(turn[k], w[k])
            w /= period
        rng = np.random.default_rng(self.seed)
        n = arrivals.shape[0]
        if self.noise_pos > 0.0:
            p = p + rng.normal(0.0, self.noise_pos, size=(n, 3))
        if self.noise_rot > 0.0:
            q = _perturb(q, rng.normal(0.0, self.noise_rot, size=(n, 3)))
        extra = np.random.default_rng([self.seed, 1])  # its own stream: white noise unchanged
        if self.velocity:
            _, _, v, w = traj.interpolate(t_meas - self.velocity_lag)
            v = v + extra.normal(0.0, self.noise_vel, size=(n, 3)) if self.noise_vel else v
            w = w + extra.normal(0.0, self.noise_angvel, size=(n, 3)) if self.noise_angvel else w
        p = p + self._position_error(arrivals, extra)
        # the wearer's other segments, where the trajectory carries them: the suit measures
        # them with the torso, so they share its position error (its drift moves them all)
        seg, head_q = traj.body_at(t_meas)
        if seg is not None:
            seg = seg + (p - p_true)[:, None, :]

        def body(k: int) -> tuple[FloatArray | None, FloatArray | None]:
            return (None if seg is None else seg[k], None if head_q is None else head_q[k])

        if self.true_velocity:
            return [TorsoSample(float(t_meas[k]), p[k], q[k], v[k], w[k], *body(k))
                    for k in range(n)]  # fmt: skip
        # the suit's channel carries what was measured: a recording's own velocities only
        keep_v = self.velocity and traj.has_v
        keep_w = self.velocity and traj.has_w
        return [
            TorsoSample(
                float(t_meas[k]), p[k], q[k], v[k] if keep_v else None, w[k] if keep_w else None,
                *body(k),
            )
            for k in range(n)
        ]

    def _position_error(self, arrivals: FloatArray, rng: np.random.Generator) -> FloatArray:
        """Drift (random walk) plus re-anchoring jumps (steps that stay) at ``arrivals`` (m)."""
        n = arrivals.shape[0]
        err = np.zeros((n, 3))
        if self.drift > 0.0 and n > 1:
            steps = rng.normal(0.0, 1.0, size=(n, 3)) * (self.drift * np.sqrt(np.diff(
                arrivals, prepend=arrivals[0]))[:, None])  # fmt: skip
            err += np.cumsum(steps, axis=0)
        if self.jump_rate > 0.0 and self.jump_size > 0.0 and n > 1:
            span = float(arrivals[-1] - arrivals[0])
            count = rng.poisson(self.jump_rate * span)
            times = np.sort(rng.uniform(arrivals[0], arrivals[-1], count))
            dirs = rng.normal(size=(count, 3))
            dirs *= self.jump_size / np.linalg.norm(dirs, axis=1, keepdims=True)
            for t_jump, d in zip(times, dirs, strict=True):
                err[arrivals >= t_jump] += d
        return err


def _perturb(q: FloatArray, rotvec: FloatArray) -> FloatArray:
    """``exp(rotvec) ⊗ q`` row by row, quaternions ``(w, x, y, z)`` with w ≥ 0."""
    angle = np.linalg.norm(rotvec, axis=1)
    half = 0.5 * angle
    scale = np.where(angle > 1e-15, np.sin(half) / np.where(angle > 0, angle, 1.0), 0.5)
    dq = np.column_stack((np.cos(half), rotvec * scale[:, None]))
    out = quat_multiply(dq.T, q.T).T
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    out[out[:, 0] < 0.0] *= -1.0
    return out

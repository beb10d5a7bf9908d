"""Sensor model: how the controller sees the torso (rate, latency, noise).

The Xsens MVN suit streams poses at 60 Hz; each sample describes the body ``latency`` seconds
before it reaches the controller and carries measurement noise. Sample k arrives at
``k / rate`` and holds the pose at ``k / rate − latency`` (the user stood still before t = 0),
with white Gaussian noise of standard deviation ``noise_pos`` (m, per axis) on the position and a
random rotation of standard deviation ``noise_rot`` (rad, per axis of its rotation vector)
applied in Σ_I to the orientation. Seeded, so runs are reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.errors import ConfigError
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.spatial import FloatArray, quat_multiply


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
        seed: seed of the noise generator.
    """

    rate: float = 60.0
    latency: float = 0.030
    noise_pos: float = 0.001
    noise_rot: float = float(np.deg2rad(0.2))
    true_velocity: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.rate > 0.0:
            raise ConfigError(f"sensor rate must be > 0 Hz, got {self.rate}")
        if not self.latency >= 0.0:
            raise ConfigError(f"sensor latency must be >= 0 s, got {self.latency}")
        if not (self.noise_pos >= 0.0 and self.noise_rot >= 0.0):
            raise ConfigError("sensor noise must be >= 0")

    def arrival_times(self, duration: float) -> FloatArray:
        """Arrival times ``k / rate`` of the samples within ``[0, duration]`` (s)."""
        return np.arange(0.0, duration + 1e-9, 1.0 / self.rate)

    def measure(self, traj: TorsoTrajectory, arrivals: FloatArray) -> list[TorsoSample]:
        """The samples that arrive at ``arrivals`` (s), in order."""
        t_meas = traj.t[0] + arrivals - self.latency
        p, q, v, w = traj.interpolate(t_meas)
        if self.true_velocity:
            period = 1.0 / self.rate
            p1, q1, _, _ = traj.interpolate(t_meas + period)
            v = (p1 - p) / period
            w = np.array([_rotvec(d) for d in quat_multiply(q1.T, (q * [1, -1, -1, -1]).T).T])
            w /= period
        rng = np.random.default_rng(self.seed)
        n = arrivals.shape[0]
        if self.noise_pos > 0.0:
            p = p + rng.normal(0.0, self.noise_pos, size=(n, 3))
        if self.noise_rot > 0.0:
            q = _perturb(q, rng.normal(0.0, self.noise_rot, size=(n, 3)))
        samples = []
        for k in range(n):
            samples.append(
                TorsoSample(
                    float(t_meas[k]),
                    p[k],
                    q[k],
                    v[k] if self.true_velocity else None,
                    w[k] if self.true_velocity else None,
                )
            )
        return samples


def _rotvec(q: FloatArray) -> FloatArray:
    """Rotation vector (rad) of a unit quaternion (w, x, y, z)."""
    v = q[1:] if q[0] >= 0.0 else -q[1:]
    s = float(np.linalg.norm(v))
    return v * (2.0 * np.arctan2(s, abs(q[0])) / s) if s > 1e-12 else 2.0 * v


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

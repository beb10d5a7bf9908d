"""The noisy-input floor: a Rauch–Tung–Striebel smoothing of the very samples a method got.

The ``oracle`` baseline is fed the truth, which no sensor gives; under noise the floor that
compares like with like is the same strict QP fed a *non-causal, zero-lag* estimate made from
the *same* noisy samples: the constant-acceleration Kalman filter of
:mod:`sracomp.compensation.estimation` (white-jerk process noise, per axis; the suit's velocity
channel fused where the samples carry it) run forward over the whole take, then the RTS
backward pass (Rauch, Tung & Striebel 1965: ``C_k = P_k Fᵀ P⁻_{k+1}⁻¹``,
``x̂_k = x_k + C_k (x̂_{k+1} − x⁻_{k+1})``). Orientations are smoothed as rotation vectors
``φ = log(q ⊗ q₀*)`` relative to the first sample (torso rotations stay far below π), with
ω mapped to φ̇ by ``J_l(φ)⁻¹``.

:class:`SmoothedSensor` wraps a :class:`~sracomp.motion.sensor.SensorModel`: it draws the
noisy samples (drift, jumps, lost packets included), smooths them over the whole take and hands
the controller, at every nominal instant ``k / rate``, the smoothed pose at that very instant
(no latency) with the smoothed mean velocity over the period the command is held.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sracomp.compensation.estimation import KalmanTuning
from sracomp.compensation.linalg import left_jacobian_inverse_apply
from sracomp.motion.sensor import SensorModel
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.spatial import FloatArray, quat_conjugate, quat_from_rotvec, quat_multiply


def rts_smooth(
    t: FloatArray,
    z: FloatArray,
    process: float,
    meas: float,
    rate: FloatArray | None = None,
    meas_rate: float = 1.0,
) -> tuple[FloatArray, FloatArray]:
    """Smoothed value and rate of ``z`` (N, 3) measured at times ``t`` (s), per axis, under
    the constant-acceleration model with white-jerk PSD ``process`` and measurement noise
    standard deviation ``meas`` (and, with ``rate`` (N, 3), rate measurements of standard
    deviation ``meas_rate``). Starts at rest at the first measurement, as the controller's
    filters do. Returns ``(value, rate)``, both (N, 3)."""
    n = len(t)
    x = np.zeros((n, 3, 3))  # filtered (sample, state, axis)
    xp = np.zeros((n, 3, 3))  # predicted
    pf = np.zeros((n, 3, 3))
    pp = np.zeros((n, 3, 3))
    f_all = np.zeros((n, 3, 3))
    state = np.zeros((3, 3))
    state[0] = z[0]
    cov = np.diag([meas**2, 0.01**2, 0.1**2])
    for k in range(n):
        if k > 0:
            dt = t[k] - t[k - 1]
            f = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
            d2 = dt * dt
            qm = process * np.array(
                [[d2 * d2 * dt / 20, d2 * d2 / 8, d2 * dt / 6],
                 [d2 * d2 / 8, d2 * dt / 3, d2 / 2],
                 [d2 * dt / 6, d2 / 2, dt]]
            )  # fmt: skip
            state = f @ state
            cov = f @ cov @ f.T + qm
            f_all[k] = f
        xp[k], pp[k] = state, cov
        rows = [(0, z[k], meas**2)]
        if rate is not None:
            rows.append((1, rate[k], meas_rate**2))
        for i, zi, r2 in rows:  # sequential scalar updates, the same gain on every axis
            s = cov[i, i] + r2
            gain = cov[:, i] / s
            state = state + np.outer(gain, zi - state[i])
            cov = cov - np.outer(gain, cov[i])
        x[k], pf[k] = state, cov
    smooth = x.copy()
    for k in range(n - 2, -1, -1):
        c = pf[k] @ f_all[k + 1].T @ np.linalg.inv(pp[k + 1])
        smooth[k] = x[k] + c @ (smooth[k + 1] - xp[k + 1])
    return smooth[:, 0, :], smooth[:, 1, :]


def _log(q: FloatArray) -> FloatArray:
    """Rotation vectors (N, 3) of unit quaternions (N, 4), w, x, y, z."""
    q = np.where(q[:, :1] < 0.0, -q, q)
    s = np.linalg.norm(q[:, 1:], axis=1)
    angle = 2.0 * np.arctan2(s, q[:, 0])
    scale = np.where(s > 1e-12, angle / np.where(s > 0, s, 1.0), 2.0)
    return q[:, 1:] * scale[:, None]


def smooth_samples(
    samples: list[TorsoSample], tuning: KalmanTuning, sensor: SensorModel
) -> TorsoTrajectory:
    """The RTS-smoothed torso trajectory of ``samples`` (their own time stamps), with the
    sensor's stated noise as the measurement noise and ``tuning``'s process noise."""
    t = np.array([s.t for s in samples])
    p = np.array([s.p for s in samples])
    q = np.array([s.q for s in samples])
    has_v = all(s.v is not None for s in samples)
    has_w = all(s.w is not None for s in samples)
    r_pos = max(sensor.noise_pos, 1e-5)
    r_rot = max(sensor.noise_rot, 1e-5)
    v = np.array([s.v for s in samples]) if has_v else None
    p_s, _ = rts_smooth(t, p, tuning.process_pos, r_pos, v, max(sensor.noise_vel, 1e-4))
    q0 = q[0]
    phi = _log(quat_multiply(q.T, np.tile(quat_conjugate(q0), (len(q), 1)).T).T)
    rate = None
    if has_w:
        rate = np.zeros_like(phi)
        for k, s in enumerate(samples):
            left_jacobian_inverse_apply(phi[k], np.asarray(s.w, dtype=np.float64), rate[k])
    phi_s, _ = rts_smooth(t, phi, tuning.process_rot, r_rot, rate,
                          max(sensor.noise_angvel, 1e-5))  # fmt: skip
    q_s = np.array([quat_multiply(quat_from_rotvec(f), q0) for f in phi_s])
    return TorsoTrajectory(t, p_s, q_s, name="rts-smoothed samples")


@dataclass(frozen=True)
class SmoothedSensor:
    """The noisy-input floor's sensing: ``noisy``'s samples of a take, RTS-smoothed over the
    whole take, handed on at every nominal instant ``k / rate`` without latency (see the
    module docstring). ``tuning``: the process noise of the smoother."""

    noisy: SensorModel
    tuning: KalmanTuning = field(default_factory=KalmanTuning)

    @property
    def rate(self) -> float:
        """Sample rate (Hz)."""
        return self.noisy.rate

    def arrival_times(self, duration: float) -> FloatArray:
        """The nominal instants ``k / rate`` within ``[0, duration]`` (s)."""
        return self.noisy.arrival_times(duration)

    def observe(self, traj: TorsoTrajectory) -> tuple[list[TorsoSample], FloatArray]:
        """The smoothed samples at every nominal instant and those instants (s)."""
        noisy, _ = self.noisy.observe(traj)
        smooth = smooth_samples(noisy, self.tuning, self.noisy)
        arrivals = self.arrival_times(traj.duration)
        t = traj.t[0] + arrivals
        period = 1.0 / self.rate
        p, q, _, _ = smooth.interpolate(t)
        p1, q1, _, _ = smooth.interpolate(t + period)
        v = (p1 - p) / period
        w = _log(quat_multiply(q1.T, (q * [1, -1, -1, -1]).T).T) / period
        return [TorsoSample(float(t[k]), p[k], q[k], v[k], w[k]) for k in range(len(t))], arrivals

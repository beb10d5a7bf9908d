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

from sracomp.compensation.estimation import (
    START_ACC_SD,
    START_RATE_SD,
    KalmanTuning,
    process_noise,
    propagate_cov,
    shared_update,
)
from sracomp.motion.sensor import SensorModel
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.spatial import FloatArray
from sracomp.spatial.kernels import left_jacobian_inverse_apply, qmul_conj, quat_log, rotate_by


def rts_smooth(
    t: FloatArray,
    z: FloatArray,
    process: float,
    meas: float,
    rate: FloatArray | None = None,
    meas_rate: float = 1.0,
    start_sd: tuple[float, float] = (START_RATE_SD[0], START_ACC_SD[0]),
) -> tuple[FloatArray, FloatArray]:
    """Smoothed value and rate of ``z`` (N, 3) measured at times ``t`` (s), per axis, under
    the constant-acceleration model with white-jerk PSD ``process`` and measurement noise
    standard deviation ``meas`` (and, with ``rate`` (N, 3), rate measurements of standard
    deviation ``meas_rate``). The forward pass is the controller's own Kalman kernels
    (:func:`~sracomp.compensation.estimation.process_noise`, ``propagate_cov``,
    ``shared_update``), starting at rest at the first measurement with the rate and
    acceleration standard deviations ``start_sd`` (default the controller's position filter's);
    the backward pass is Rauch–Tung–Striebel's. Returns ``(value, rate)``, both (N, 3)."""
    n = len(t)
    xf = np.zeros((n, 3, 3))  # filtered (sample, state, axis)
    xp = np.zeros((n, 3, 3))  # predicted
    pf = np.zeros((n, 3, 3))
    pp = np.zeros((n, 3, 3))
    fm = np.zeros((n, 3, 3))  # transition into each sample
    state = np.zeros((3, 3))
    state[0] = z[0]
    cov = np.diag([meas**2, start_sd[0] ** 2, start_sd[1] ** 2])
    qm = np.zeros((3, 3))
    for k in range(n):
        if k > 0:
            dt = float(t[k] - t[k - 1])
            fm[k] = [[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]]
            state = fm[k] @ state
            process_noise(process, dt, qm)
            propagate_cov(cov, dt, qm, cov)
        xp[k], pp[k] = state, cov
        shared_update(state, cov, 0, z[k], meas**2)
        if rate is not None:
            shared_update(state, cov, 1, rate[k], meas_rate**2)
        xf[k], pf[k] = state, cov
    smooth = xf.copy()
    for k in range(n - 2, -1, -1):
        c = pf[k] @ fm[k + 1].T @ np.linalg.inv(pp[k + 1])
        smooth[k] = xf[k] + c @ (smooth[k + 1] - xp[k + 1])
    return smooth[:, 0, :], smooth[:, 1, :]


def smooth_samples(
    samples: list[TorsoSample], tuning: KalmanTuning, sensor: SensorModel
) -> TorsoTrajectory:
    """The RTS-smoothed torso trajectory of ``samples`` (their own time stamps), with the
    sensor's stated noise as the measurement noise and ``tuning``'s process noise."""
    t = np.array([s.t for s in samples])
    p = np.array([s.p for s in samples])
    has_v = all(s.v is not None for s in samples)
    has_w = all(s.w is not None for s in samples)
    v = np.array([s.v for s in samples]) if has_v else None
    p_s, _ = rts_smooth(t, p, tuning.process_pos, max(sensor.noise_pos, 1e-5), v,
                        max(sensor.noise_vel, 1e-4))  # fmt: skip
    q0 = np.asarray(samples[0].q, dtype=np.float64)
    phi = np.zeros((len(samples), 3))  # φ = log(q ⊗ q₀*), and φ̇ = J_l(φ)⁻¹ ω
    rate = np.zeros_like(phi) if has_w else None
    tmp = np.zeros(4)
    for k, s in enumerate(samples):
        qmul_conj(np.asarray(s.q, dtype=np.float64), q0, tmp)
        quat_log(tmp, phi[k])
        if rate is not None:
            left_jacobian_inverse_apply(phi[k], np.asarray(s.w, dtype=np.float64), rate[k])
    phi_s, _ = rts_smooth(t, phi, tuning.process_rot, max(sensor.noise_rot, 1e-5), rate,
                          max(sensor.noise_angvel, 1e-5),
                          (START_RATE_SD[1], START_ACC_SD[1]))  # the rotation filter's  # fmt: skip
    q_s = np.zeros((len(samples), 4))
    for k in range(len(samples)):
        rotate_by(q0, phi_s[k], q_s[k], tmp)  # exp(φ) ⊗ q₀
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
        """The smoothed samples at every nominal instant and those instants (s): the smoothed
        take sampled as the oracle samples the truth (no latency, no noise, the mean velocity
        over the period the command is held), on the take's own clock."""
        noisy, _ = self.noisy.observe(traj)
        smooth = smooth_samples(noisy, self.tuning, self.noisy)
        arrivals = self.arrival_times(traj.duration)
        # the smoothed take starts at the first sample's stamp, a latency before traj's start
        exact = SensorModel.exact(self.rate)
        return exact.measure(smooth, arrivals + (traj.t[0] - smooth.t[0])), arrivals

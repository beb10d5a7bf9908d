"""Torso motion estimation from the sampled poses, with prediction past the sensor delay.

Every estimator takes torso samples (Σ_I; positions m, quaternions w, x, y, z) and answers
:meth:`~Estimator.predict`: the torso pose, velocity (m/s) and angular velocity (rad/s, Σ_I) at
``h`` seconds after the newest sample's time stamp.

* ``fd`` — backward finite differences of successive samples (what a controller can do with
  nothing but the poses); prediction extrapolates at constant velocity.
* ``sample`` — the velocities carried by the samples (the MVN stream's type 21/22, the ROS
  bridge's twist, or the simulator's truth for the oracle); missing angular velocity falls back
  to finite differences.
* ``kalman`` — a constant-acceleration Kalman filter (white-jerk process noise, per axis) on the
  position, and one on the rotation vector φ of the orientation relative to a reference taken at
  reset (``R = exp(φ) R_ref``, angular velocity ``ω = J_l(φ) φ̇`` with the left Jacobian of
  SO(3)). Time steps are the samples' own, so irregular timestamps and dropped samples are
  handled; prediction uses the filter's model: ``p + v h + a h²/2``.
* ``imm`` — an interacting multiple model estimator (Blom & Bar-Shalom) per axis, mixing the
  constant-acceleration filter above with a *static* model (value constant up to a tiny random
  walk, rate and acceleration zero). A person standing at the working position is mostly still:
  there the static model wins and the sensor noise is averaged away; when they move, the
  constant-acceleration model takes over within a few samples. The same on the orientation
  matters most: a 0.2° orientation noise moves the EE target by about 2 mm at the arm's 0.5 m
  lever unless it is filtered, and only a still-or-moving model filters it hard when still.

The small 3×3 filter algebra is written out by hand: it runs on the hot path, where numpy's
per-call overhead would dominate.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from sracomp.errors import ConfigError
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import (
    FloatArray,
    quat_conjugate,
    quat_from_rotvec,
    quat_multiply,
    quat_normalize,
)

ESTIMATORS = ("fd", "sample", "kalman", "imm")


@dataclass
class TorsoState:
    """Torso pose and velocities at one instant (Σ_I): p (m), v (m/s), q (w,x,y,z), w (rad/s)."""

    p: FloatArray = field(default_factory=lambda: np.zeros(3))
    v: FloatArray = field(default_factory=lambda: np.zeros(3))
    q: FloatArray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    w: FloatArray = field(default_factory=lambda: np.zeros(3))


def quat_log(q: FloatArray) -> FloatArray:
    """Rotation vector (rad) of a unit quaternion (w, x, y, z), shortest path."""
    w = q[0]
    v = q[1:] if w >= 0.0 else -q[1:]
    s = math.sqrt(float(v @ v))
    if s < 1e-12:
        return 2.0 * v
    return (2.0 * math.atan2(s, abs(w)) / s) * v


def left_jacobian(phi: FloatArray) -> FloatArray:
    """Left Jacobian of SO(3): ``ω = J_l(φ) φ̇`` for ``R = exp(φ) R_ref`` (ω in the world)."""
    theta = math.sqrt(float(phi @ phi))
    x, y, z = phi
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    if theta < 1e-6:
        return np.eye(3) + 0.5 * k
    a = (1.0 - math.cos(theta)) / theta**2
    b = (theta - math.sin(theta)) / theta**3
    return np.eye(3) + a * k + b * (k @ k)


def _rotate_by(q: FloatArray, rotvec: FloatArray) -> FloatArray:
    """``exp(rotvec) ⊗ q`` (a world-frame increment), w >= 0."""
    return quat_normalize(quat_multiply(quat_from_rotvec(rotvec), q))


class FiniteDifferenceEstimator:
    """Backward finite differences of successive samples (zero velocity on the first one)."""

    name = "fd"

    def __init__(self) -> None:
        self.t = 0.0
        self._state = TorsoState()

    def reset(self, sample: TorsoSample) -> None:
        """Start from ``sample`` at rest."""
        self.t = sample.t
        s = self._state
        s.p[:] = sample.p
        s.q[:] = sample.q
        s.v[:] = 0.0
        s.w[:] = 0.0

    def update(self, sample: TorsoSample) -> bool:
        """Take a new sample; False (state unchanged) if its time does not advance."""
        dt = sample.t - self.t
        if not dt > 0.0:
            return False
        s = self._state
        np.subtract(sample.p, s.p, out=s.v)
        s.v /= dt
        s.w[:] = quat_log(quat_multiply(sample.q, quat_conjugate(s.q))) / dt
        s.p[:] = sample.p
        s.q[:] = sample.q
        self.t = sample.t
        return True

    def predict(self, h: float, out: TorsoState) -> None:
        """Constant-velocity extrapolation ``h`` s past the newest sample."""
        s = self._state
        np.multiply(s.v, h, out=out.p)
        out.p += s.p
        out.v[:] = s.v
        out.w[:] = s.w
        out.q[:] = s.q if h == 0.0 else _rotate_by(s.q, s.w * h)


class SampleVelocityEstimator(FiniteDifferenceEstimator):
    """Velocities carried by the samples; a sample without a linear velocity is rejected."""

    name = "sample"

    def reset(self, sample: TorsoSample) -> None:
        """Start from ``sample`` (with its velocities if it has them)."""
        super().reset(sample)
        if sample.v is not None:
            self._state.v[:] = sample.v
        if sample.w is not None:
            self._state.w[:] = sample.w

    def update(self, sample: TorsoSample) -> bool:
        """Take a new sample; False if it has no velocity or its time does not advance."""
        if sample.v is None:
            return False
        if not super().update(sample):
            return False
        self._state.v[:] = sample.v
        if sample.w is not None:
            self._state.w[:] = sample.w
        return True


@dataclass(frozen=True)
class KalmanTuning:
    """Noise parameters of the constant-acceleration Kalman filters.

    Defaults were tuned on the presets for a sensor with 1 mm / 0.2° noise at 60 Hz.

    Attributes:
        process_pos: white-jerk power spectral density of the position (m²/s⁵).
        meas_pos: position measurement noise standard deviation (m).
        process_rot: white angular-jerk PSD of the rotation vector (rad²/s⁵).
        meas_rot: orientation measurement noise standard deviation (rad).
    """

    process_pos: float = 0.1
    meas_pos: float = 0.001
    process_rot: float = 0.03
    meas_rot: float = 0.0035

    def __post_init__(self) -> None:
        for name in ("process_pos", "meas_pos", "process_rot", "meas_rot"):
            if not (getattr(self, name) > 0.0 and math.isfinite(getattr(self, name))):
                raise ConfigError(f"Kalman {name} must be a finite number > 0")


class _CaFilter:
    """Three independent constant-acceleration filters sharing one model and covariance.

    State ``x`` is 3×3: rows (value, rate, acceleration), columns the axes. The measurement is
    the value on every axis with the same noise, so one 3×3 covariance serves all three axes.
    """

    def __init__(self, q: float, r: float) -> None:
        self.q = q
        self.r2 = r * r
        self.x = np.zeros((3, 3))
        self.P = np.zeros((3, 3))

    def reset(self, value: FloatArray, rate_sd: float, acc_sd: float) -> None:
        self.x[:] = 0.0
        self.x[0] = value
        self.P[:] = 0.0
        self.P[0, 0] = self.r2
        self.P[1, 1] = rate_sd * rate_sd
        self.P[2, 2] = acc_sd * acc_sd

    def predict(self, dt: float) -> None:
        x, P, q = self.x, self.P, self.q
        dt2 = dt * dt
        x[0] += dt * x[1] + 0.5 * dt2 * x[2]
        x[1] += dt * x[2]
        f = np.array([[1.0, dt, 0.5 * dt2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        qm = q * np.array(
            [
                [dt2 * dt2 * dt / 20.0, dt2 * dt2 / 8.0, dt2 * dt / 6.0],
                [dt2 * dt2 / 8.0, dt2 * dt / 3.0, dt2 / 2.0],
                [dt2 * dt / 6.0, dt2 / 2.0, dt],
            ]
        )
        self.P = f @ P @ f.T + qm

    def correct(self, z: FloatArray) -> None:
        P = self.P
        gain = P[:, 0] / (P[0, 0] + self.r2)
        innov = z - self.x[0]
        self.x += np.outer(gain, innov)
        self.P = P - np.outer(gain, P[0, :])

    def extrapolate(self, h: float) -> tuple[FloatArray, FloatArray]:
        x = self.x
        return x[0] + h * x[1] + 0.5 * h * h * x[2], x[1] + h * x[2]


class KalmanEstimator:
    """Constant-acceleration Kalman filters on torso position and orientation (see module)."""

    name = "kalman"

    def __init__(self, tuning: KalmanTuning | None = None) -> None:
        self.tuning = tuning or KalmanTuning()
        tu = self.tuning
        self._pos = _CaFilter(tu.process_pos, tu.meas_pos)
        self._rot = _CaFilter(tu.process_rot, tu.meas_rot)
        self._q_ref = np.array([1.0, 0.0, 0.0, 0.0])
        self.t = 0.0

    def reset(self, sample: TorsoSample) -> None:
        """Start at ``sample``, at rest (the user stands still when the home frame is taken)."""
        self.t = sample.t
        self._q_ref = quat_normalize(sample.q)
        self._pos.reset(sample.p, 0.01, 0.1)
        self._rot.reset(np.zeros(3), 0.02, 0.2)

    def update(self, sample: TorsoSample) -> bool:
        """Predict to the sample's time and correct with it; False if time does not advance."""
        dt = sample.t - self.t
        if not dt > 0.0:
            return False
        self._pos.predict(dt)
        self._pos.correct(sample.p)
        self._rot.predict(dt)
        phi = quat_log(quat_multiply(sample.q, quat_conjugate(self._q_ref)))
        self._rot.correct(phi)
        self.t = sample.t
        if float(self._rot.x[0] @ self._rot.x[0]) > 1.0:  # > 1 rad from the reference
            self._rebase()
        return True

    def _rebase(self) -> None:
        """Move the orientation reference to the current estimate (keeps φ small)."""
        phi = self._rot.x[0].copy()
        omega = left_jacobian(phi) @ self._rot.x[1]
        alpha = left_jacobian(phi) @ self._rot.x[2]
        self._q_ref = _rotate_by(self._q_ref, phi)
        self._rot.x[0] = 0.0
        self._rot.x[1] = omega  # J_l(0) = E
        self._rot.x[2] = alpha

    def predict(self, h: float, out: TorsoState) -> None:
        """Filtered state extrapolated ``h`` s past the newest sample with the CA model."""
        p, v = self._pos.extrapolate(h)
        out.p[:] = p
        out.v[:] = v
        phi, phidot = self._rot.extrapolate(h)
        out.q[:] = _rotate_by(self._q_ref, phi)
        out.w[:] = left_jacobian(phi) @ phidot


@dataclass(frozen=True)
class ImmTuning(KalmanTuning):
    """:class:`KalmanTuning` plus the static model and the mode switching of the IMM.

    Attributes:
        static_walk: random-walk PSD of the static model's value (m²/s or rad²/s).
        stay: probability of staying in the same mode from one sample to the next.
    """

    static_walk: float = 1e-9
    stay: float = 0.99

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.static_walk > 0.0 and 0.5 < self.stay < 1.0):
            raise ConfigError("IMM needs static_walk > 0 and 0.5 < stay < 1")


class _ImmFilter:
    """Per-axis two-mode IMM: mode 0 static, mode 1 constant acceleration (see module).

    Arrays: ``x`` (2 modes, 3 axes, 3 states), ``P`` (2, 3, 3, 3), ``mu`` (2, 3).
    """

    def __init__(self, q_ca: float, r: float, walk: float, stay: float) -> None:
        self.q = q_ca
        self.walk = walk
        self.r2 = r * r
        self.trans = np.array([[stay, 1.0 - stay], [1.0 - stay, stay]])
        self.x = np.zeros((2, 3, 3))
        self.P = np.zeros((2, 3, 3, 3))
        self.mu = np.full((2, 3), 0.5)

    def reset(self, value: FloatArray, rate_sd: float, acc_sd: float) -> None:
        self.x[:] = 0.0
        self.x[:, :, 0] = value
        self.P[:] = 0.0
        self.P[:, :, 0, 0] = self.r2
        self.P[1, :, 1, 1] = rate_sd * rate_sd
        self.P[1, :, 2, 2] = acc_sd * acc_sd
        self.mu[0] = 0.9  # the user stands still at homing
        self.mu[1] = 0.1

    def step(self, z: FloatArray, dt: float) -> None:
        trans, mu = self.trans, self.mu
        c = trans.T @ mu  # (2, axes): predicted mode probabilities
        mix = trans[:, :, None] * mu[:, None, :] / c[None, :, :]  # (from i, to j, axes)
        x_old, p_old = self.x.copy(), self.P.copy()
        lik = np.empty((2, 3))
        dt2 = dt * dt
        f = np.array([[1.0, dt, 0.5 * dt2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        qm = self.q * np.array(
            [
                [dt2 * dt2 * dt / 20.0, dt2 * dt2 / 8.0, dt2 * dt / 6.0],
                [dt2 * dt2 / 8.0, dt2 * dt / 3.0, dt2 / 2.0],
                [dt2 * dt / 6.0, dt2 / 2.0, dt],
            ]
        )
        for j in range(2):
            w = mix[:, j, :]  # (from i, axes)
            x0 = np.einsum("ia,ias->as", w, x_old)
            d = x_old - x0[None]
            p0 = np.einsum("ia,iast->ast", w, p_old + d[..., :, None] * d[..., None, :])
            if j == 0:  # static: the value random-walks, rate and acceleration are zero
                x = np.zeros((3, 3))
                x[:, 0] = x0[:, 0]
                p = np.zeros((3, 3, 3))
                p[:, 0, 0] = p0[:, 0, 0] + self.walk * dt
            else:
                x = x0 @ f.T
                p = f @ p0 @ f.T + qm
            s = p[:, 0, 0] + self.r2  # (axes,)
            gain = p[:, :, 0] / s[:, None]  # (axes, states)
            innov = z - x[:, 0]
            self.x[j] = x + gain * innov[:, None]
            self.P[j] = p - gain[:, :, None] * p[:, 0, None, :]
            lik[j] = np.exp(-0.5 * innov * innov / s) / np.sqrt(2.0 * math.pi * s)
        post = c * lik + 1e-300
        self.mu = post / post.sum(axis=0, keepdims=True)

    def estimate(self) -> FloatArray:
        """Mode-weighted state, (axes, states)."""
        return np.einsum("ja,jas->as", self.mu, self.x)

    def extrapolate(self, h: float) -> tuple[FloatArray, FloatArray]:
        x = self.estimate()
        return x[:, 0] + h * x[:, 1] + 0.5 * h * h * x[:, 2], x[:, 1] + h * x[:, 2]

    def shift(self, delta: FloatArray) -> None:
        """Move every mode's value by ``-delta`` (after re-referencing)."""
        self.x[:, :, 0] -= delta


class ImmEstimator(KalmanEstimator):
    """IMM (static / constant acceleration) on torso position and orientation (see module)."""

    name = "imm"

    def __init__(self, tuning: ImmTuning | None = None) -> None:
        self.tuning = tuning or ImmTuning()
        tu = self.tuning
        self._pos_imm = _ImmFilter(tu.process_pos, tu.meas_pos, tu.static_walk, tu.stay)
        self._rot_imm = _ImmFilter(tu.process_rot, tu.meas_rot, tu.static_walk, tu.stay)
        self._q_ref = np.array([1.0, 0.0, 0.0, 0.0])
        self.t = 0.0

    def reset(self, sample: TorsoSample) -> None:
        """Start at ``sample``, still."""
        self.t = sample.t
        self._q_ref = quat_normalize(sample.q)
        self._pos_imm.reset(sample.p, 0.01, 0.1)
        self._rot_imm.reset(np.zeros(3), 0.02, 0.2)

    def update(self, sample: TorsoSample) -> bool:
        """Mix, predict to the sample's time, correct; False if time does not advance."""
        dt = sample.t - self.t
        if not dt > 0.0:
            return False
        self._pos_imm.step(sample.p, dt)
        phi = quat_log(quat_multiply(sample.q, quat_conjugate(self._q_ref)))
        self._rot_imm.step(phi, dt)
        self.t = sample.t
        est = self._rot_imm.estimate()[:, 0]
        if float(est @ est) > 1.0:  # > 1 rad from the reference: re-reference
            self._q_ref = _rotate_by(self._q_ref, est)
            self._rot_imm.shift(est)
        return True

    def predict(self, h: float, out: TorsoState) -> None:
        """Mode-weighted state extrapolated ``h`` s past the newest sample."""
        p, v = self._pos_imm.extrapolate(h)
        out.p[:] = p
        out.v[:] = v
        phi, phidot = self._rot_imm.extrapolate(h)
        out.q[:] = _rotate_by(self._q_ref, phi)
        out.w[:] = left_jacobian(phi) @ phidot

    @property
    def still_probability(self) -> FloatArray:
        """Probability of the static mode per position axis (a diagnostic)."""
        return self._pos_imm.mu[0].copy()


class CompiledEstimator:
    """The estimator ``name`` run by the compiled kernels of :mod:`~sracomp.compensation.
    fastpath` — the same maths as the classes above (tested to agree within 1e-12), without
    numpy's per-call overhead: the IMM's update drops from ~120 µs to ~1 µs.

    Used by the controller's methods that are not compiled as a whole (``hqp``, ``pink``,
    ``rjm_release = "auto"``) when numba is installed.
    """

    def __init__(self, name: str, tuning: ImmTuning) -> None:
        from sracomp.compensation import fastpath

        self.name = name
        self._fastpath = fastpath
        self._code = fastpath.ESTIMATOR_CODES[name]
        self._ip = np.zeros(fastpath.I_SIZE, dtype=np.int64)
        self._ip[fastpath.I_ESTIMATOR] = self._code
        self._fp = np.zeros(fastpath.F_SIZE)
        fastpath.pack_tuning(tuning, self._fp)
        self._est = np.zeros(fastpath.E_SIZE)
        self._work = fastpath.workspace(6)
        self._none = np.zeros(3)

    @property
    def t(self) -> float:
        """Time of the newest sample taken (s)."""
        return float(self._est[self._fastpath.E_T])

    def reset(self, sample: TorsoSample) -> None:
        """Start at ``sample``, still (as the estimator ``name`` does)."""
        self._fastpath.reset_state(self._est, self._ip, self._fp, sample, sample.q)

    def update(self, sample: TorsoSample) -> bool:
        """Take a new sample; False (state unchanged) if the estimator refuses it."""
        v, w = sample.v, sample.w
        return bool(
            self._fastpath.estimator_update(
                self._code,
                self._fp,
                self._est,
                float(sample.t),
                sample.p,
                sample.q,
                self._none if v is None else v,
                v is not None,
                self._none if w is None else w,
                w is not None,
                self._work,
            )
        )

    def predict(self, h: float, out: TorsoState) -> None:
        """The estimate ``h`` s past the newest sample."""
        self._fastpath.estimator_predict(
            self._code, self._est, float(h), out.p, out.q, out.v, out.w, self._work
        )


Estimator = (
    FiniteDifferenceEstimator | SampleVelocityEstimator | KalmanEstimator | CompiledEstimator
)


def make_estimator(
    name: str, tuning: KalmanTuning | None = None, *, compiled: bool = False
) -> Estimator:
    """The estimator called ``name`` (see :data:`ESTIMATORS`); with ``compiled`` (and numba
    installed) the same estimator on the compiled kernels."""
    if compiled and name in ESTIMATORS:
        from sracomp.compensation import fastpath

        if fastpath.available():
            if tuning is None or isinstance(tuning, ImmTuning):
                return CompiledEstimator(name, tuning or ImmTuning())
            return CompiledEstimator(name, ImmTuning(**dataclasses.asdict(tuning)))
    if name == "fd":
        return FiniteDifferenceEstimator()
    if name == "sample":
        return SampleVelocityEstimator()
    if name == "kalman":
        return KalmanEstimator(tuning)
    if name == "imm":
        return ImmEstimator(tuning if isinstance(tuning, ImmTuning) else None)
    raise ConfigError(f"velocity estimator must be one of {', '.join(ESTIMATORS)}, not {name!r}")

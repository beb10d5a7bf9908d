"""Torso motion estimation from the sampled poses, with prediction past the sensor delay.

Every estimator takes torso samples (Σ_I; positions m, quaternions w, x, y, z) and answers
:meth:`Estimator.predict`: the torso pose, velocity (m/s) and angular velocity (rad/s, Σ_I) at
``h`` seconds after the newest sample's time stamp.

* ``fd`` — backward finite differences of successive samples (what a controller can do with
  nothing but the poses); prediction extrapolates at constant velocity.
* ``sample`` — the velocities carried by the samples (the MVN stream's type 21/22, the ROS
  bridge's twist, or the simulator's truth for the oracle); missing angular velocity falls back
  to finite differences; a sample without a linear velocity is refused.
* ``suit`` — the suit's own velocity channel where a sample carries it (types 21/22, an MVNX
  file's ``velocity``/``angularVelocity``, a bridge's twist), finite differences where it does
  not: what the paper's system had (its controller took v_H from the suit).
* ``kalman`` — a constant-acceleration Kalman filter (white-jerk process noise, per axis) on the
  position, and one on the rotation vector φ of the orientation relative to a reference taken at
  reset (``R = exp(φ) R_ref``, angular velocity ``ω = J_l(φ) φ̇`` with the left Jacobian of
  SO(3)). Time steps are the samples' own, so irregular timestamps and dropped samples are
  handled; prediction uses the filter's model: ``p + v h + a h²/2``.
* ``imm`` — an interacting multiple model estimator (Blom & Bar-Shalom) per axis, mixing the
  constant-acceleration filter above with a *static* model (value constant up to a tiny random
  walk, rate and acceleration zero). A person standing at the working position is mostly still:
  there the static model wins and the sensor noise is averaged away; when they move, the
  constant-acceleration model takes over within a few samples.

Kalman and IMM can also **fuse the suit's velocity channel** (``fuse_velocity``): after the
position, the sample's linear velocity is a measurement of the rate (noise ``meas_vel``), and
its angular velocity, mapped to the rotation vector's rate by ``φ̇ = J_l(φ)⁻¹ ω``, one of the
rotation's rate (``meas_angvel``); in the IMM it also weighs the modes (the static model
predicts zero rate). And they can **estimate the measurement noise online** (``adaptive``):
the variance of the third differences of the samples (positions; rotation increments), which
is ``20 σ²`` for white noise of standard deviation σ and nearly free of the motion's own part
at 60 Hz (a jerk of 10 m/s³ adds 0.05 mm), averaged over the last ``ADAPT_TAU`` seconds, sets
σ (at least ``ADAPT_FLOOR_POS`` / ``ADAPT_FLOOR_ROT``) in place of ``meas_pos`` / ``meas_rot``
once ``ADAPT_WARMUP`` samples have been seen: clean data then gets a filter that does not lag,
noisy data one that averages. The velocity channel is judged against the poses the same way
(:func:`channel_noise`): each increment of the samples less the channel's trapezoid over it
(Σ_I) has variance ``2 σ²`` from the poses' own noise and ``σ_c² dt² / 2`` from the
channel's; what exceeds :data:`CHANNEL_POSE_MARGIN` times the poses' share sets σ_c (never
below ``meas_vel`` / ``meas_angvel``). A channel that does not integrate to the poses — the
real MVN 2019 take's angular velocity disagrees with its orientations by 0.055 rad/s against
the configured 0.002 — is then fused as what it is, one that does (a gyroscope's, the
synthetic conditions', MVN 4.2.4's Meri-020 at 0.001 rad/s) as configured.

The filters are numba kernels over a named state (a record of
:func:`sracomp.compensation.state.estimator_state`): the one implementation, used by the
controller's step and by :class:`Estimator` alike (plain Python with ``NUMBA_DISABLE_JIT=1``).
The 3×3 algebra is written out by hand because numpy's per-call overhead would dominate on the
hot path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from sracomp.compensation import state
from sracomp.compensation.codes import (
    EST_FD,
    EST_KALMAN,
    EST_SAMPLE,
    EST_SUIT,
    ESTIMATOR_CODES,
    ESTIMATORS,
)
from sracomp.compensation.options import ControllerConfig
from sracomp.config import check_value, field_default
from sracomp.errors import ConfigError
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import FloatArray
from sracomp.spatial.kernels import (
    left_jacobian_apply,
    left_jacobian_inverse_apply,
    njit,
    qmul_conj,
    quat_log,
    rotate_by,
)

# codes up to EST_SUIT take the samples directly; EST_KALMAN filters; EST_IMM mixes two filters

#: Online noise estimation: averaging time constant (s), samples before it is used, floors
#: of the estimated standard deviations (m, rad) — a perfect recording still gets a filter.
ADAPT_TAU = 2.0
ADAPT_WARMUP = 10
ADAPT_FLOOR_POS = 5e-5
ADAPT_FLOOR_ROT = 1e-4
#: The velocity channel's consistency with the poses (:func:`channel_noise`): disagreements
#: seen before it is used, and how many times the poses' own share of them (``2 σ²``) is
#: taken off first — the margin keeps the estimate's scatter on noisy poses (1 mm / 0.2° at
#: 60 Hz: ±20 % over the warm-up) from passing for an inconsistent channel.
CHANNEL_WARMUP = 10
CHANNEL_POSE_MARGIN = 2.0
#: Standard deviations the filters start with at homing, (position, rotation): of the rate
#: (m/s, rad/s) and of the acceleration (m/s², rad/s²).
START_RATE_SD = (0.01, 0.02)
START_ACC_SD = (0.1, 0.2)
#: Strong tracking (with ``adaptive``): averaging time of the innovations' mean square (s) and
#: the largest fading factor.
STF_TAU = 0.1
STF_MAX = 1e6


@dataclass
class TorsoState:
    """Torso pose and velocities at one instant (Σ_I): p (m), v (m/s), q (w,x,y,z), w (rad/s)."""

    p: FloatArray = field(default_factory=lambda: np.zeros(3))
    v: FloatArray = field(default_factory=lambda: np.zeros(3))
    q: FloatArray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    w: FloatArray = field(default_factory=lambda: np.zeros(3))


def _tuning_field(name: str) -> Any:
    """A tuning field whose default and checks are controller option ``name``'s."""
    return field(default=field_default(ControllerConfig, name), metadata={"option": name})


@dataclass(frozen=True)
class KalmanTuning:
    """Noise parameters of the constant-acceleration Kalman filters (and the IMM's static
    model). Defaults were tuned on the presets for a sensor with 1 mm / 0.2° noise at 60 Hz.

    Attributes:
        process_pos: white-jerk power spectral density of the position (m²/s⁵).
        meas_pos: position measurement noise standard deviation (m).
        process_rot: white angular-jerk PSD of the rotation vector (rad²/s⁵).
        meas_rot: orientation measurement noise standard deviation (rad).
        static_walk: IMM: random-walk PSD of the static model's value (m²/s or rad²/s).
        stay: IMM: probability of staying in the same mode from one sample to the next.
        meas_vel: noise of the suit's linear velocity channel (m/s), when fused.
        meas_angvel: noise of its angular velocity channel (rad/s), when fused.
        fuse_velocity: fuse the samples' velocities where they carry them.
        adaptive: estimate the position/orientation measurement noise online (see the module
            docstring); ``meas_pos`` / ``meas_rot`` until it has enough samples.
    """

    process_pos: float = _tuning_field("kf_process_pos")
    meas_pos: float = _tuning_field("kf_meas_pos")
    process_rot: float = _tuning_field("kf_process_rot")
    meas_rot: float = _tuning_field("kf_meas_rot")
    static_walk: float = _tuning_field("imm_static_walk")
    stay: float = _tuning_field("imm_stay")
    meas_vel: float = _tuning_field("kf_meas_vel")
    meas_angvel: float = _tuning_field("kf_meas_angvel")
    fuse_velocity: bool = _tuning_field("kf_fuse_velocity")
    adaptive: bool = _tuning_field("kf_adaptive")

    def __post_init__(self) -> None:
        for f in fields(self):  # the controller options' own checks, by their names
            check_value(ControllerConfig, f.metadata["option"], getattr(self, f.name))

    @classmethod
    def of(cls, config: ControllerConfig) -> KalmanTuning:
        """The Kalman/IMM tuning of a controller config."""
        return cls(**{f.name: getattr(config, f.metadata["option"]) for f in fields(cls)})

    def options(self) -> dict[str, object]:
        """The controller options (:class:`ControllerConfig` keys) of this tuning."""
        return {f.metadata["option"]: getattr(self, f.name) for f in fields(self)}


#: The IMM's parameters are the Kalman filter's plus the static model's (one class since 0.2).
ImmTuning = KalmanTuning


@njit
def process_noise(q, dt, qm):
    """White-jerk process noise of the constant-acceleration model over dt (3×3)."""
    dt2 = dt * dt
    qm[0, 0] = q * (dt2 * dt2 * dt / 20.0)
    qm[0, 1] = q * (dt2 * dt2 / 8.0)
    qm[0, 2] = q * (dt2 * dt / 6.0)
    qm[1, 0] = q * (dt2 * dt2 / 8.0)
    qm[1, 1] = q * (dt2 * dt / 3.0)
    qm[1, 2] = q * (dt2 / 2.0)
    qm[2, 0] = q * (dt2 * dt / 6.0)
    qm[2, 1] = q * (dt2 / 2.0)
    qm[2, 2] = q * dt


@njit
def propagate_cov(p, dt, qm, out, lam=1.0):
    """out = λ F P Fᵀ + Q for the constant-acceleration F over dt (out may alias p); λ ≥ 1 the
    strong-tracking fading factor (:func:`fading_factor`), 1 for the plain filter."""
    h = 0.5 * dt * dt
    # F P: rows 0 = P0 + dt P1 + h P2, 1 = P1 + dt P2, 2 = P2
    a00 = p[0, 0] + dt * p[1, 0] + h * p[2, 0]
    a01 = p[0, 1] + dt * p[1, 1] + h * p[2, 1]
    a02 = p[0, 2] + dt * p[1, 2] + h * p[2, 2]
    a10 = p[1, 0] + dt * p[2, 0]
    a11 = p[1, 1] + dt * p[2, 1]
    a12 = p[1, 2] + dt * p[2, 2]
    a20, a21, a22 = p[2, 0], p[2, 1], p[2, 2]
    # (F P) Fᵀ: columns likewise
    out[0, 0] = lam * (a00 + dt * a01 + h * a02) + qm[0, 0]
    out[0, 1] = lam * (a01 + dt * a02) + qm[0, 1]
    out[0, 2] = lam * a02 + qm[0, 2]
    out[1, 0] = lam * (a10 + dt * a11 + h * a12) + qm[1, 0]
    out[1, 1] = lam * (a11 + dt * a12) + qm[1, 1]
    out[1, 2] = lam * a12 + qm[1, 2]
    out[2, 0] = lam * (a20 + dt * a21 + h * a22) + qm[2, 0]
    out[2, 1] = lam * (a21 + dt * a22) + qm[2, 1]
    out[2, 2] = lam * a22 + qm[2, 2]


@njit
def predicted_value_var(p, dt):
    """(F P Fᵀ)[0, 0]: the variance of the predicted value before the process noise."""
    h = 0.5 * dt * dt
    a00 = p[0, 0] + dt * p[1, 0] + h * p[2, 0]
    a01 = p[0, 1] + dt * p[1, 1] + h * p[2, 1]
    a02 = p[0, 2] + dt * p[1, 2] + h * p[2, 2]
    return a00 + dt * a01 + h * a02


@njit
def fading_factor(v_ema, innov, r2, q00, m00, dt, first):
    """The strong-tracking fading factor (Zhou & Frank's suboptimal fading filter, for a
    scalar measurement of the value): ``λ = max(1, (V − r² − Q₀₀) / (F P Fᵀ)₀₀)`` with V the
    innovations' mean square over the last ``STF_TAU`` s (an exponential average; the
    innovation ``innov`` of the prediction before fading). A filter whose innovations are as
    large as it expects keeps λ = 1 (the tuned filter); one that lags a motion its process
    noise underrates (clean real data, a dancer) sees innovations far beyond them and lets
    the measurements through. Returns (the new V, λ)."""
    w = 1.0 if first else min(1.0, dt / STF_TAU)
    v_new = v_ema + w * (innov * innov - v_ema)
    lam = 1.0
    if m00 > 0.0:
        lam = max(1.0, min((v_new - r2 - q00) / m00, STF_MAX))
    return v_new, lam


@njit
def correct_cov(p, row, g0, g1, g2):
    """P ← P − g P[row, :] after a scalar measurement of state ``row`` (0 the value, 1 the
    rate) with gain g (3×3)."""
    r0, r1, r2 = p[row, 0], p[row, 1], p[row, 2]
    for i in range(3):
        g = g0 if i == 0 else (g1 if i == 1 else g2)
        p[i, 0] -= g * r0
        p[i, 1] -= g * r1
        p[i, 2] -= g * r2


@njit
def shared_update(x, p, row, z, r2):
    """Correct x (state, axis) by a measurement z (axis) of state ``row`` (0 the value, 1 the
    rate) of variance r2 on every axis, with one 3×3 covariance P shared by the axes."""
    s = p[row, row] + r2
    g0, g1, g2 = p[0, row] / s, p[1, row] / s, p[2, row] / s
    for a in range(3):
        innov = z[a] - x[row, a]
        x[0, a] += g0 * innov
        x[1, a] += g1 * innov
        x[2, a] += g2 * innov
    correct_cov(p, row, g0, g1, g2)


@njit
def axis_update(xs, p, row, z, r2):
    """Correct one axis' state xs (3,) and covariance P (3×3) by a measurement z of state
    ``row`` of variance r2; returns the innovation and its variance (for a likelihood)."""
    s = p[row, row] + r2
    g0, g1, g2 = p[0, row] / s, p[1, row] / s, p[2, row] / s
    innov = z - xs[row]
    xs[0] += g0 * innov
    xs[1] += g1 * innov
    xs[2] += g2 * innov
    correct_cov(p, row, g0, g1, g2)
    return innov, s


@njit
def kalman_step(x, p, q, r2, z, dt, qm, zv, has_v, rv2, vi, track):
    """The constant-acceleration filter over dt, then the correction with z (and, with
    ``has_v``, with the rate measurement zv of variance rv2): x (state, axis), one 3×3
    covariance P shared by the axes (the same noise on each). With ``track`` the prediction
    is faded by :func:`fading_factor` of the axes' mean innovation square (``vi[0]``)."""
    dt2 = dt * dt
    for a in range(3):
        x[0, a] += dt * x[1, a] + 0.5 * dt2 * x[2, a]
        x[1, a] += dt * x[2, a]
    process_noise(q, dt, qm)
    lam = 1.0
    if track:
        e2 = 0.0
        for a in range(3):
            e2 += (z[a] - x[0, a]) ** 2
        vi[0], lam = fading_factor(max(vi[0], 0.0), math.sqrt(e2 / 3.0), r2, qm[0, 0],
                                   predicted_value_var(p, dt), dt, vi[0] < 0.0)  # fmt: skip
    propagate_cov(p, dt, qm, p, lam)
    shared_update(x, p, 0, z, r2)
    if has_v:
        shared_update(x, p, 1, zv, rv2)


@njit
def _gauss(innov, s):
    """The normal density of an innovation of variance s."""
    return math.exp(-0.5 * innov * innov / s) / math.sqrt(2.0 * math.pi * s)


@njit
def imm_step(x, p, mu, stay, q, walk, r2, z, dt, x_old, p_old, qm, zv, has_v, rv2, vi, track):
    """IMM step: mix, predict each mode (static, CA), correct, re-weight.

    x (mode, axis, state), P (mode, axis, 3, 3), mu (mode, axis); x_old, p_old scratch. With
    ``has_v`` the rate measurement zv (variance rv2) corrects the CA mode and weighs both (the
    static mode predicts a zero rate, exactly). With ``track`` the CA mode's prediction is
    faded by :func:`fading_factor` (``vi`` (axis,) its innovations' mean square, negative
    before the first).
    """
    for j in range(2):
        for a in range(3):
            for i in range(3):
                x_old[j, a, i] = x[j, a, i]
                for k in range(3):
                    p_old[j, a, i, k] = p[j, a, i, k]
    process_noise(q, dt, qm)
    for a in range(3):
        c0 = stay * mu[0, a] + (1.0 - stay) * mu[1, a]  # predicted mode probabilities
        c1 = (1.0 - stay) * mu[0, a] + stay * mu[1, a]
        lik0 = 0.0
        lik1 = 0.0
        for j in range(2):
            cj = c0 if j == 0 else c1
            w0 = (stay if j == 0 else 1.0 - stay) * mu[0, a] / cj  # from mode 0 into j
            w1 = (1.0 - stay if j == 0 else stay) * mu[1, a] / cj
            m0 = w0 * x_old[0, a, 0] + w1 * x_old[1, a, 0]
            m1 = w0 * x_old[0, a, 1] + w1 * x_old[1, a, 1]
            m2 = w0 * x_old[0, a, 2] + w1 * x_old[1, a, 2]
            d00, d01, d02 = x_old[0, a, 0] - m0, x_old[0, a, 1] - m1, x_old[0, a, 2] - m2
            d10, d11, d12 = x_old[1, a, 0] - m0, x_old[1, a, 1] - m1, x_old[1, a, 2] - m2
            pj = p[j, a]  # the mixed covariance of mode j, then its prediction and correction
            for s_ in range(3):
                ds0 = d00 if s_ == 0 else (d01 if s_ == 1 else d02)
                ds1 = d10 if s_ == 0 else (d11 if s_ == 1 else d12)
                for t_ in range(3):
                    dt0 = d00 if t_ == 0 else (d01 if t_ == 1 else d02)
                    dt1 = d10 if t_ == 0 else (d11 if t_ == 1 else d12)
                    pj[s_, t_] = w0 * (p_old[0, a, s_, t_] + ds0 * dt0) + w1 * (
                        p_old[1, a, s_, t_] + ds1 * dt1
                    )
            if j == 0:  # static: the value random-walks, rate and acceleration are zero
                x[0, a, 0] = m0
                x[0, a, 1] = 0.0
                x[0, a, 2] = 0.0
                p00 = pj[0, 0] + walk * dt
                for s_ in range(3):
                    for t_ in range(3):
                        pj[s_, t_] = 0.0
                pj[0, 0] = p00
            else:
                h = 0.5 * dt * dt
                x[1, a, 0] = m0 + dt * m1 + h * m2
                x[1, a, 1] = m1 + dt * m2
                x[1, a, 2] = m2
                lam = 1.0
                if track:
                    m00 = predicted_value_var(pj, dt)
                    vi[a], lam = fading_factor(max(vi[a], 0.0), z[a] - x[1, a, 0], r2, qm[0, 0],
                                               m00, dt, vi[a] < 0.0)  # fmt: skip
                propagate_cov(pj, dt, qm, pj, lam)
            innov, s = axis_update(x[j, a], pj, 0, z[a], r2)
            lik = _gauss(innov, s)
            if has_v and j == 0:
                lik *= _gauss(zv[a], rv2)
            elif has_v:
                innov, s = axis_update(x[j, a], pj, 1, zv[a], rv2)
                lik *= _gauss(innov, s)
            if j == 0:
                lik0 = lik
            else:
                lik1 = lik
        post0 = c0 * lik0 + 1e-300
        post1 = c1 * lik1 + 1e-300
        tot = post0 + post1
        mu[0, a] = post0 / tot
        mu[1, a] = post1 / tot


@njit
def imm_estimate(x, mu, out):
    """Mode-weighted state (axis, state) of one IMM filter."""
    for a in range(3):
        for s_ in range(3):
            out[a, s_] = mu[0, a] * x[0, a, s_] + mu[1, a] * x[1, a, s_]


@njit
def estimator_reset(code, tu, st, t, p, qh, v, has_v, w, has_w):
    """Start at the sample (t, p, qh): the user stands still at homing, so velocities are zero
    (``sample`` and ``suit`` take the sample's own), the Kalman filters start at rest and the
    IMM's static mode at 0.9; the online noise estimate starts over at the configured noise."""
    st.t = t
    n = math.sqrt(qh[0] * qh[0] + qh[1] * qh[1] + qh[2] * qh[2] + qh[3] * qh[3])
    sign = -1.0 if qh[0] < 0.0 else 1.0
    direct = EST_SAMPLE <= code <= EST_SUIT
    for i in range(3):
        st.p[i] = p[i]
        st.p_raw[i] = p[i]
        st.v[i] = v[i] if (direct and has_v) else 0.0
        st.w[i] = w[i] if (direct and has_w) else 0.0
    for i in range(4):
        st.q[i] = qh[i]
        st.q_raw[i] = qh[i]
        st.q_ref[i] = sign * qh[i] / n
    st.inc[:] = 0.0
    st.n_inc = 0.0
    st.vi[:] = -1.0  # no innovation yet
    st.var_pos = tu.r_pos * tu.r_pos
    st.var_rot = tu.r_rot * tu.r_rot
    _keep_channel(st, v, has_v, w, has_w)
    st.n_ch[:] = 0.0
    st.var_ch[:] = 0.0
    st.kx[:] = 0.0
    st.kp[:] = 0.0
    st.mx[:] = 0.0
    st.mp[:] = 0.0
    for f in range(2):
        r = tu.r_pos if f == 0 else tu.r_rot
        rate_sd = START_RATE_SD[f]
        acc_sd = START_ACC_SD[f]
        for a in range(3):
            value = p[a] if f == 0 else 0.0
            st.kx[f, 0, a] = value
            for mode in range(2):
                st.mx[f, mode, a, 0] = value
                st.mp[f, mode, a, 0, 0] = r * r
            st.mp[f, 1, a, 1, 1] = rate_sd * rate_sd
            st.mp[f, 1, a, 2, 2] = acc_sd * acc_sd
            st.mu[f, 0, a] = 0.9
            st.mu[f, 1, a] = 0.1
        st.kp[f, 0, 0] = r * r
        st.kp[f, 1, 1] = rate_sd * rate_sd
        st.kp[f, 2, 2] = acc_sd * acc_sd


@njit
def track_noise(st, p, qh, dt, v, has_v, w, has_w, wk):
    """Update the online estimate of the measurement noise variances (``st.var_pos`` m²,
    ``st.var_rot`` rad²) with a new raw sample: third differences of positions and of rotation
    increments (``inc[0]`` the last increments, ``inc[1]`` the ones before; position, then
    rotation), whose variance is 20 σ² for white noise. Then the velocity channel's (``v``
    m/s, ``w`` rad/s, Σ_I, where the sample and the one before carry them): the increments
    less the channel's trapezoid, :func:`_track_channel`."""
    qmul_conj(qh, st.q_raw, wk.tmp4)
    quat_log(wk.tmp4, wk.phi)  # this rotation increment (Σ_I, rad)
    e_pos = 0.0
    e_rot = 0.0
    c_pos = 0.0  # the increments less the channel's trapezoid over them (m², rad²)
    c_rot = 0.0
    for i in range(3):
        d = p[i] - st.p_raw[i]
        e = d - 2.0 * st.inc[0, i] + st.inc[1, i]
        e_pos += e * e
        e = wk.phi[i] - 2.0 * st.inc[0, 3 + i] + st.inc[1, 3 + i]
        e_rot += e * e
        e = d - 0.5 * (v[i] + st.ch_raw[i]) * dt
        c_pos += e * e
        e = wk.phi[i] - 0.5 * (w[i] + st.ch_raw[3 + i]) * dt
        c_rot += e * e
        st.inc[1, i], st.inc[0, i] = st.inc[0, i], d
        st.inc[1, 3 + i], st.inc[0, 3 + i] = st.inc[0, 3 + i], wk.phi[i]
        st.p_raw[i] = p[i]
    for i in range(4):
        st.q_raw[i] = qh[i]
    st.n_inc += 1.0
    if st.n_inc >= 3.0:  # two increments before this one: a third difference
        # the running mean first, then an exponential average over ADAPT_TAU
        alpha = max(1.0 / (st.n_inc - 2.0), min(1.0, dt / ADAPT_TAU))
        st.var_pos += alpha * (e_pos / 60.0 - st.var_pos)  # 3 axes × 20 σ²
        st.var_rot += alpha * (e_rot / 60.0 - st.var_rot)
    _track_channel(st, 0, c_pos, has_v, st.var_pos, dt)
    _track_channel(st, 1, c_rot, has_w, st.var_rot, dt)
    _keep_channel(st, v, has_v, w, has_w)


@njit
def _keep_channel(st, v, has_v, w, has_w):
    """The sample's velocity channel (``v`` m/s, ``w`` rad/s; zero where it carries none) as
    the one the next increment is judged against (:func:`_track_channel`)."""
    for i in range(3):
        st.ch_raw[i] = v[i] if has_v else 0.0
        st.ch_raw[3 + i] = w[i] if has_w else 0.0
    st.ch_has[0] = 1 if has_v else 0
    st.ch_has[1] = 1 if has_w else 0


@njit
def _track_channel(st, f, sq, has, var_pose, dt):
    """Channel ``f`` (0 the linear velocity, 1 the angular) with this increment's squared
    disagreement ``sq`` (3 axes; m², rad²) where this sample and the one before carried it:
    the running mean, then the exponential average over ADAPT_TAU, of the per-axis rate²
    ``2 (sq / 3 − m · 2 σ²) / dt²`` (``var_pose`` σ², ``m`` :data:`CHANNEL_POSE_MARGIN`) —
    a channel of white noise σ_c gives ``σ_c²``, a consistent one at most 0."""
    if not (has and st.ch_has[f] == 1 and st.n_inc >= ADAPT_WARMUP):
        return
    st.n_ch[f] += 1.0
    excess = 2.0 * (sq / 3.0 - CHANNEL_POSE_MARGIN * 2.0 * var_pose) / (dt * dt)
    alpha = max(1.0 / st.n_ch[f], min(1.0, dt / ADAPT_TAU))
    st.var_ch[f] += alpha * (excess - st.var_ch[f])


@njit
def channel_noise(tu, st):
    """The (linear m/s, angular rad/s) velocity-channel noise standard deviations the filters
    fuse with: the configured ones, or, with ``adaptive`` and ``CHANNEL_WARMUP``
    disagreements seen, the channel's measured disagreement with the poses where it is
    larger (:func:`track_noise`)."""
    r_vel, r_angvel = tu.r_vel, tu.r_angvel
    if tu.adaptive == 1 and st.n_ch[0] >= CHANNEL_WARMUP and st.var_ch[0] > r_vel * r_vel:
        r_vel = math.sqrt(st.var_ch[0])
    if tu.adaptive == 1 and st.n_ch[1] >= CHANNEL_WARMUP and st.var_ch[1] > r_angvel * r_angvel:
        r_angvel = math.sqrt(st.var_ch[1])
    return r_vel, r_angvel


@njit
def measurement_noise(tu, st):
    """The (position m, rotation rad) measurement noise standard deviations the filters use:
    the configured ones, or the online estimate once it has ``ADAPT_WARMUP`` samples."""
    if tu.adaptive == 1 and st.n_inc >= ADAPT_WARMUP:
        return (max(math.sqrt(st.var_pos), ADAPT_FLOOR_POS),
                max(math.sqrt(st.var_rot), ADAPT_FLOOR_ROT))  # fmt: skip
    return tu.r_pos, tu.r_rot


@njit
def estimator_update(code, tu, st, t, p, qh, v, has_v, w, has_w, wk):
    """Take an accepted sample; False (state unchanged) if the estimator refuses it (time
    does not advance; ``sample`` without a velocity)."""
    dt = t - st.t
    if not dt > 0.0:
        return False
    tmp4, phi = wk.tmp4, wk.phi
    if code <= EST_SUIT:  # fd / sample / suit
        if code == EST_SAMPLE and not has_v:
            return False
        qmul_conj(qh, st.q, tmp4)
        quat_log(tmp4, phi)
        for i in range(3):
            st.v[i] = (p[i] - st.p[i]) / dt
            st.w[i] = phi[i] / dt
            st.p[i] = p[i]
        for i in range(4):
            st.q[i] = qh[i]
        st.t = t
        if code != EST_FD and has_v:
            for i in range(3):
                st.v[i] = v[i]
        if code != EST_FD and has_w:
            for i in range(3):
                st.w[i] = w[i]
        return True
    if tu.adaptive == 1:
        track_noise(st, p, qh, dt, v, has_v, w, has_w, wk)
    r_pos, r_rot = measurement_noise(tu, st)
    r_vel, r_angvel = channel_noise(tu, st)
    fuse_v = tu.fuse_vel == 1 and has_v
    fuse_w = tu.fuse_vel == 1 and has_w
    qmul_conj(qh, st.q_ref, tmp4)
    quat_log(tmp4, phi)
    if fuse_w:  # the rotation vector's rate: φ̇ = J_l(φ)⁻¹ ω
        left_jacobian_inverse_apply(phi, w, wk.omega)
    track = tu.adaptive == 1
    if code == EST_KALMAN:
        kalman_step(st.kx[0], st.kp[0], tu.q_pos, r_pos**2, p, dt, wk.qm, v, fuse_v,
                    r_vel**2, st.vi[0], track)  # fmt: skip
        kalman_step(st.kx[1], st.kp[1], tu.q_rot, r_rot**2, phi, dt, wk.qm, wk.omega, fuse_w,
                    r_angvel**2, st.vi[1], track)  # fmt: skip
        st.t = t
        xr = st.kx[1]
        if xr[0, 0] ** 2 + xr[0, 1] ** 2 + xr[0, 2] ** 2 > 1.0:
            # > 1 rad from the reference: move the reference to the estimate (keeps φ small)
            for i in range(3):
                phi[i] = xr[0, i]
                wk.rate[i] = xr[1, i]
            left_jacobian_apply(phi, wk.rate, wk.omega)
            for i in range(3):
                wk.rate[i] = xr[2, i]
            left_jacobian_apply(phi, wk.rate, wk.alpha)
            rotate_by(st.q_ref, phi, wk.q_new, tmp4)
            for i in range(4):
                st.q_ref[i] = wk.q_new[i]
            for i in range(3):
                xr[0, i] = 0.0
                xr[1, i] = wk.omega[i]  # J_l(0) = E
                xr[2, i] = wk.alpha[i]
        return True
    imm_step(st.mx[0], st.mp[0], st.mu[0], tu.stay, tu.q_pos, tu.walk, r_pos**2, p, dt,
             wk.x_old, wk.p_old, wk.qm, v, fuse_v, r_vel**2, st.vi[0], track)  # fmt: skip
    imm_step(st.mx[1], st.mp[1], st.mu[1], tu.stay, tu.q_rot, tu.walk, r_rot**2, phi, dt,
             wk.x_old, wk.p_old, wk.qm, wk.omega, fuse_w, r_angvel**2, st.vi[1],
             track)  # fmt: skip
    st.t = t
    xe = wk.xs
    imm_estimate(st.mx[1], st.mu[1], xe)
    if xe[0, 0] ** 2 + xe[1, 0] ** 2 + xe[2, 0] ** 2 > 1.0:  # re-reference
        for i in range(3):
            phi[i] = xe[i, 0]
        rotate_by(st.q_ref, phi, wk.q_new, tmp4)
        for i in range(4):
            st.q_ref[i] = wk.q_new[i]
        for j in range(2):
            for i in range(3):
                st.mx[1, j, i, 0] -= phi[i]
    return True


@njit
def estimator_predict(code, st, h, out_p, out_q, out_v, out_w, wk):
    """The estimate ``h`` s past the newest sample: constant velocity (fd / sample) or the
    constant-acceleration model (Kalman / IMM, mode-weighted)."""
    tmp4 = wk.tmp4
    if code <= EST_SUIT:
        for i in range(3):
            out_p[i] = st.v[i] * h + st.p[i]
            out_v[i] = st.v[i]
            out_w[i] = st.w[i]
        if h == 0.0:
            for i in range(4):
                out_q[i] = st.q[i]
        else:
            for i in range(3):
                wk.phi[i] = st.w[i] * h
            rotate_by(st.q, wk.phi, out_q, tmp4)
        return
    xs, phi, phidot = wk.xs, wk.phi, wk.rate
    for f in range(2):
        if code == EST_KALMAN:
            for a in range(3):
                for s_ in range(3):
                    xs[a, s_] = st.kx[f, s_, a]
        else:
            imm_estimate(st.mx[f], st.mu[f], xs)
        for a in range(3):
            val = xs[a, 0] + h * xs[a, 1] + 0.5 * h * h * xs[a, 2]
            rate = xs[a, 1] + h * xs[a, 2]
            if f == 0:
                out_p[a] = val
                out_v[a] = rate
            else:
                phi[a] = val
                phidot[a] = rate
    rotate_by(st.q_ref, phi, out_q, tmp4)
    left_jacobian_apply(phi, phidot, out_w)


_NO_VELOCITY = np.zeros(3)


class Estimator:
    """The estimator ``name`` (see the module docstring) on its own, for replays, analyses and
    tests; the controller runs the same kernels inside its step."""

    def __init__(self, name: str = "fd", tuning: KalmanTuning | None = None) -> None:
        if name not in ESTIMATOR_CODES:
            raise ConfigError(
                f"velocity estimator must be one of {', '.join(ESTIMATORS)}, not {name!r}"
            )
        self.name = name
        self.tuning = tuning or KalmanTuning()
        self._code = ESTIMATOR_CODES[name]
        self._params = state.params_of(ControllerConfig(estimator=name, **self.tuning.options()))
        self.state = state.estimator_state()
        self._work = state.work(6)

    def __repr__(self) -> str:
        return f"Estimator({self.name!r}, {self.tuning!r})"

    @property
    def t(self) -> float:
        """Time of the newest sample taken (s)."""
        return float(self.state[0].t)

    @staticmethod
    def _parts(sample: TorsoSample) -> tuple:
        v, w = sample.v, sample.w
        return (
            float(sample.t), np.asarray(sample.p, dtype=np.float64),
            np.asarray(sample.q, dtype=np.float64),
            _NO_VELOCITY if v is None else np.asarray(v, dtype=np.float64), v is not None,
            _NO_VELOCITY if w is None else np.asarray(w, dtype=np.float64), w is not None,
        )  # fmt: skip

    def reset(self, sample: TorsoSample) -> None:
        """Start at ``sample``, still."""
        estimator_reset(self._code, self._params[0], self.state[0], *self._parts(sample))

    def update(self, sample: TorsoSample) -> bool:
        """Take a new sample; False (state unchanged) if the estimator refuses it."""
        parts = self._parts(sample)
        return bool(
            estimator_update(self._code, self._params[0], self.state[0], *parts, self._work[0])
        )

    def predict(self, h: float, out: TorsoState) -> None:
        """The estimate ``h`` s past the newest sample into ``out``."""
        estimator_predict(self._code, self.state[0], float(h), out.p, out.q, out.v, out.w,
                          self._work[0])  # fmt: skip

    @property
    def still_probability(self) -> FloatArray:
        """IMM: probability of the static mode per position axis (a diagnostic)."""
        return self.state[0].mu[0, 0].copy()

    @property
    def channel_noise(self) -> tuple[float, float]:
        """Kalman/IMM: the (linear m/s, angular rad/s) velocity-channel noise the filters fuse
        with now (:func:`channel_noise`: the configured, or its measured disagreement with
        the poses)."""
        r_vel, r_angvel = channel_noise(self._params[0], self.state[0])
        return float(r_vel), float(r_angvel)


def make_estimator(name: str, tuning: KalmanTuning | None = None) -> Estimator:
    """The estimator called ``name`` (see :data:`ESTIMATORS`)."""
    return Estimator(name, tuning)

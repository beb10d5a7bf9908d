"""Mount calibration: estimate the torso → arm-base transform (the paper's P2) from a session.

A session gives, per sample k, the torso pose from the suit (``p_H,k`` m in Σ_I, ``R_H,k``) and
the EE position in Σ_B from the arm's forward kinematics ``b_k = p_E^B(θ_k)`` (m). With the
mount (``p_HB`` m in Σ_H, ``R_B^H``) the EE is at

    e_k = p_H,k + R_H,k (p_HB + R_B^H b_k)            (Σ_I)

Two procedures, each a nonlinear least-squares problem over SE(3), solved by Gauss–Newton on
left perturbations (R ← exp([δθ]×) R, p ← p + δp; scipy's ``Rotation`` for exp):

* **fixed point** (no external sensor): the EE is held on one point of the world while the
  wearer moves, so ``e_k = p*`` for all k; unknowns: the mount (6) and p* (3). Residuals
  ``e_k − p*`` (m).
* **tracker**: an external tracker measures the EE position ``y_k`` in its own world frame;
  unknowns: the mount (6) and the registration Σ_I → tracker (``R_W``, ``p_W``, 6). Residuals
  ``R_W e_k + p_W − y_k`` (m).

The covariance of the estimate is σ² (JᵀJ)⁻¹ at the solution (J the residuals' Jacobian, σ² the
residual variance per coordinate); its square roots are the 1-σ uncertainties of the six mount
parameters. The same matrix says what the motion could observe: a mount parameter whose
uncertainty is large was not separated from the others (e.g. a wearer who only translates
cannot reveal the lever arm), and :attr:`MountFit.poorly_observed` names it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from sracomp.errors import SracompError
from sracomp.kinematics.mount import Mount
from sracomp.spatial import FloatArray

#: Uncertainties (1 σ) above these flag a mount parameter as poorly observed: m and rad.
OBSERVED_POSITION = 0.001
OBSERVED_ANGLE = math.radians(0.2)
MOUNT_PARAMETERS = ("x", "y", "z", "rx", "ry", "rz")
#: A fit beyond these is not written without --force: uncertainties (1 σ: m, rad) that leave a
#: parameter unknown rather than poorly known, a residual (m) no rigid mount explains, an
#: estimate farther from the nominal mount (m, rad) than any harness adjustment.
UNKNOWN_POSITION = 0.01
UNKNOWN_ANGLE = math.radians(2.0)
IMPLAUSIBLE_RESIDUAL = 0.01
IMPLAUSIBLE_SHIFT = 0.25
IMPLAUSIBLE_TURN = math.radians(45.0)


@dataclass(frozen=True)
class MountFit:
    """A calibrated mount.

    Attributes:
        mount: the estimate (Σ_B in Σ_H).
        std: 1-σ uncertainty of (x, y, z) in m and of the rotation vector (rx, ry, rz) in rad,
            in Σ_H.
        covariance: 6×6 covariance of those six (m², rad²).
        residual_rms: RMS of the residuals per coordinate (m).
        samples: samples used; procedure: ``fixed-point`` or ``tracker``.
        extra: the other unknowns: ``point`` (m, Σ_I) or ``registration`` (R_W, p_W).
    """

    mount: Mount
    std: FloatArray
    covariance: FloatArray
    residual_rms: float
    samples: int
    procedure: str
    extra: dict[str, FloatArray] = field(default_factory=dict)

    @property
    def unobservable(self) -> list[str]:
        """The mount parameters the session leaves unknown (uncertainty above 10 mm / 2°)."""
        limits = (UNKNOWN_POSITION,) * 3 + (UNKNOWN_ANGLE,) * 3
        return [n for n, s, lim in zip(MOUNT_PARAMETERS, self.std, limits, strict=True)
                if not s <= lim]  # fmt: skip

    def implausible(self, nominal: Mount) -> str | None:
        """Why this fit cannot be a real mount, or None: its residual, or its distance from
        the ``nominal`` mount the harness was set to."""
        if not self.residual_rms <= IMPLAUSIBLE_RESIDUAL:
            return (
                f"the residual is {1000 * self.residual_rms:.1f} mm RMS (> "
                f"{1000 * IMPLAUSIBLE_RESIDUAL:g}): no rigid mount explains the session"
            )
        shift = float(np.linalg.norm(self.mount.p_hb - nominal.p_hb))
        turn = float(Rotation.from_matrix(self.mount.r_hb @ nominal.r_hb.T).magnitude())
        if shift > IMPLAUSIBLE_SHIFT or turn > IMPLAUSIBLE_TURN:
            return (
                f"the estimate is {1000 * shift:.0f} mm and {math.degrees(turn):.0f}° from the "
                f"nominal mount (at most {1000 * IMPLAUSIBLE_SHIFT:g} mm and "
                f"{math.degrees(IMPLAUSIBLE_TURN):g}° are plausible)"
            )
        return None

    @property
    def poorly_observed(self) -> list[str]:
        """The mount parameters whose uncertainty exceeds 1 mm / 0.2°."""
        limits = (OBSERVED_POSITION,) * 3 + (OBSERVED_ANGLE,) * 3
        return [n for n, s, lim in zip(MOUNT_PARAMETERS, self.std, limits, strict=True)
                if not s <= lim]  # fmt: skip


def _rot(rv: FloatArray) -> FloatArray:
    return Rotation.from_rotvec(rv).as_matrix()


def _ee_world(
    p_h: FloatArray, r_h: FloatArray, b: FloatArray, p_hb: FloatArray, r_hb: FloatArray
) -> FloatArray:
    """e_k = p_H,k + R_H,k (p_HB + R_B^H b_k) for all k (m, Σ_I); r_h (K, 3, 3)."""
    return p_h + np.einsum("kij,kj->ki", r_h, p_hb + b @ r_hb.T)


def smooth_torso(
    t: FloatArray, p_h: FloatArray, q_h: FloatArray, window: float = 0.5
) -> tuple[FloatArray, FloatArray]:
    """Zero-phase smoothing of the suit's torso samples before a fit: a Savitzky–Golay filter
    (cubic, ``window`` s) on the positions (m) and the sign-continuous quaternion components
    (w, x, y, z; renormalised). Why: the torso orientation is a regressor of the fit, and its
    white noise (0.2° per sample) attenuates the estimated lever arm by about (σ_noise /
    σ_motion)² — 0.5 mm for a ±5–10° motion; smoothing over 0.5 s divides that noise variance
    by ~30 while a wearer's motion (periods of seconds) passes unchanged."""
    from scipy.signal import savgol_filter

    t = np.asarray(t, dtype=np.float64)
    dt = float(np.median(np.diff(t)))
    n = round(window / dt) | 1  # odd
    if n < 5 or n >= len(t):
        return np.asarray(p_h, dtype=np.float64), np.asarray(q_h, dtype=np.float64)
    q = np.array(q_h, dtype=np.float64)
    flips = np.cumsum(np.sum(q[1:] * q[:-1], axis=1) < 0.0) % 2
    q[1:][flips == 1] *= -1.0
    p = savgol_filter(np.asarray(p_h, dtype=np.float64), n, 3, axis=0)
    q = savgol_filter(q, n, 3, axis=0)
    return p, q / np.linalg.norm(q, axis=1, keepdims=True)


def _check(p_h: FloatArray, q_h: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    p_h = np.asarray(p_h, dtype=np.float64)
    q_h = np.asarray(q_h, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    k = len(p_h)
    if p_h.shape != (k, 3) or q_h.shape != (k, 4) or b.shape != (k, 3):
        raise SracompError("calibration needs K torso positions, K quaternions and K EE points")
    if k < 30:
        raise SracompError(f"calibration needs at least 30 samples, got {k}")
    if not (np.all(np.isfinite(p_h)) and np.all(np.isfinite(q_h)) and np.all(np.isfinite(b))):
        raise SracompError("calibration data must be finite")
    # quaternions (w, x, y, z) → scipy's (x, y, z, w)
    r_h = Rotation.from_quat(q_h[:, [1, 2, 3, 0]]).as_matrix()
    return p_h, r_h


def _skew_rows(v: FloatArray) -> FloatArray:
    """[v_k]× for every row v_k of (K, 3): (K, 3, 3)."""
    out = np.zeros((len(v), 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return out


def _gauss_newton(
    step: Callable[..., tuple[FloatArray, FloatArray] | None], n: int, iterations: int = 50
) -> tuple[FloatArray, float, int]:
    """Gauss–Newton on the manifold: ``step()`` returns the residuals r (3K,) and Jacobian J
    (3K, n) with respect to left perturbations at the current estimate, and ``step(delta)``
    applies one. Returns the covariance σ² (JᵀJ)⁻¹, σ (per coordinate, m) and the iterations.

    Why by hand rather than scipy's least_squares: with finite differences over rotation
    vectors it ran to its evaluation limit (1 200) without meeting its tolerances on the
    tracker problem; the analytic Jacobian on left perturbations converges in a few steps."""
    done = 0
    while done < iterations:
        r, jac = step()
        delta = np.linalg.lstsq(jac, -r, rcond=None)[0]
        step(delta)
        done += 1
        if np.max(np.abs(delta)) < 1e-12:
            break
    r, jac = step()
    sigma2 = float(r @ r) / max(len(r) - n, 1)
    return sigma2 * _information_inverse(jac.T @ jac), math.sqrt(sigma2), done


#: Eigenvalues of JᵀJ below this fraction of the largest are directions the data do not see.
UNOBSERVED = 1e-12


def _information_inverse(info: FloatArray) -> FloatArray:
    """(JᵀJ)⁻¹ with infinite variance along the directions the data do not see.

    A pseudo-inverse would drop those directions — variance 0, a parameter the data cannot
    fix reported as known (a lever arm no rotation separates came out at ±5 mm) — and its
    round-off can leave a diagonal slightly negative (a NaN σ). Here the eigenvalues of JᵀJ
    below ``UNOBSERVED`` of the largest count as unseen: every parameter with a share in such a
    direction gets an infinite variance on the diagonal; the rest is the inverse over the seen
    directions."""
    w, v = np.linalg.eigh(info)
    seen = w > UNOBSERVED * max(float(w.max()), 0.0)
    cov = (v[:, seen] / w[seen]) @ v[:, seen].T
    if not np.all(seen):
        blind = np.max(np.abs(v[:, ~seen]), axis=1) > 1e-9
        cov[np.flatnonzero(blind), np.flatnonzero(blind)] = np.inf
    return cov


def _mount_of(nominal: Mount, x: FloatArray) -> Mount:
    return Mount(nominal.p_hb + x[:3], _rot(x[3:6]) @ nominal.r_hb, nominal.side)


def fit_fixed_point(p_h: FloatArray, q_h: FloatArray, ee_b: FloatArray, nominal: Mount) -> MountFit:
    """The fixed-point procedure (module docstring): torso positions ``p_h`` (K, 3) m in Σ_I,
    orientations ``q_h`` (K, 4) w, x, y, z, EE positions ``ee_b`` (K, 3) m in Σ_B; ``nominal``
    the configured mount (the starting point)."""
    p_h, r_h = _check(p_h, q_h, ee_b)
    b = np.asarray(ee_b, dtype=np.float64)
    st = {"p": nominal.p_hb.copy(), "r": nominal.r_hb.copy()}
    st["x"] = _ee_world(p_h, r_h, b, st["p"], st["r"]).mean(axis=0)
    k = len(b)

    def step(delta: FloatArray | None = None) -> tuple[FloatArray, FloatArray] | None:
        if delta is not None:
            st["p"] = st["p"] + delta[:3]
            st["r"] = _rot(delta[3:6]) @ st["r"]
            st["x"] = st["x"] + delta[6:9]
            return None
        rb = b @ st["r"].T  # R_B^H b_k
        r = (_ee_world(p_h, r_h, b, st["p"], st["r"]) - st["x"]).ravel()
        jac = np.zeros((k, 3, 9))
        jac[:, :, :3] = r_h  # ∂e/∂δp = R_H
        jac[:, :, 3:6] = -r_h @ _skew_rows(rb)  # ∂e/∂δθ = −R_H [R_B^H b]×
        jac[:, :, 6:9] = -np.eye(3)  # ∂(e − p*)/∂p*
        return r, jac.reshape(3 * k, 9)

    cov, rms, _ = _gauss_newton(step, 9)
    mount = Mount(st["p"], st["r"], nominal.side)
    return MountFit(mount, np.sqrt(np.diag(cov[:6, :6])), cov[:6, :6], rms, k, "fixed-point",
                    {"point": st["x"]})  # fmt: skip


def fit_tracker(
    p_h: FloatArray, q_h: FloatArray, ee_b: FloatArray, tracked: FloatArray, nominal: Mount
) -> MountFit:
    """The tracker procedure (module docstring): as :func:`fit_fixed_point`, with ``tracked``
    (K, 3) the EE positions the tracker measured in its own frame (m)."""
    p_h, r_h = _check(p_h, q_h, ee_b)
    b = np.asarray(ee_b, dtype=np.float64)
    y = np.asarray(tracked, dtype=np.float64)
    if y.shape != p_h.shape or not np.all(np.isfinite(y)):
        raise SracompError("the tracker positions must be K finite points, like the torso's")
    # start the registration from a Kabsch fit of the nominal prediction onto the tracker
    e0 = _ee_world(p_h, r_h, b, nominal.p_hb, nominal.r_hb)
    rot0, _ = Rotation.align_vectors(y - y.mean(axis=0), e0 - e0.mean(axis=0))
    st = {"p": nominal.p_hb.copy(), "r": nominal.r_hb.copy(), "rw": rot0.as_matrix()}
    st["pw"] = y.mean(axis=0) - st["rw"] @ e0.mean(axis=0)
    k = len(b)

    def step(delta: FloatArray | None = None) -> tuple[FloatArray, FloatArray] | None:
        if delta is not None:
            st["p"] = st["p"] + delta[:3]
            st["r"] = _rot(delta[3:6]) @ st["r"]
            st["rw"] = _rot(delta[6:9]) @ st["rw"]
            st["pw"] = st["pw"] + delta[9:12]
            return None
        rb = b @ st["r"].T
        e = _ee_world(p_h, r_h, b, st["p"], st["r"])
        we = e @ st["rw"].T
        r = (we + st["pw"] - y).ravel()
        jac = np.zeros((k, 3, 12))
        wr = st["rw"] @ r_h  # (K, 3, 3): R_W R_H
        jac[:, :, :3] = wr
        jac[:, :, 3:6] = -wr @ _skew_rows(rb)
        jac[:, :, 6:9] = -_skew_rows(we)  # ∂(R_W e)/∂δφ = −[R_W e]×
        jac[:, :, 9:12] = np.eye(3)
        return r, jac.reshape(3 * k, 12)

    cov, rms, _ = _gauss_newton(step, 12)
    mount = Mount(st["p"], st["r"], nominal.side)
    return MountFit(mount, np.sqrt(np.diag(cov[:6, :6])), cov[:6, :6], rms, k, "tracker",
                    {"r_w": st["rw"], "p_w": st["pw"]})  # fmt: skip


def calibrate_mount(
    t: FloatArray,
    p_h: FloatArray,
    q_h: FloatArray,
    ee_b: FloatArray,
    nominal: Mount,
    tracked: FloatArray | None = None,
    smooth: float = 0.5,
) -> MountFit:
    """Calibrate from a session: times ``t`` (s), the suit's torso samples (``p_h`` m in Σ_I,
    ``q_h`` w, x, y, z), the EE positions in Σ_B (m), and — for the tracker procedure — the
    tracker's EE positions (m); without them the fixed-point procedure. The torso samples are
    smoothed first (:func:`smooth_torso`, ``smooth`` s, 0: not); the residuals are then
    correlated over that window, so the covariance is scaled by its length in samples (the
    number of independent residuals is that much smaller)."""
    p, q = (p_h, q_h) if smooth <= 0.0 else smooth_torso(t, p_h, q_h, smooth)
    if tracked is None:
        fit = fit_fixed_point(p, q, ee_b, nominal)
    else:
        fit = fit_tracker(p, q, ee_b, tracked, nominal)
    if smooth <= 0.0:
        return fit
    dt = float(np.median(np.diff(np.asarray(t, dtype=np.float64))))
    n = max(1.0, round(smooth / dt))
    return dataclasses.replace(fit, covariance=fit.covariance * n, std=fit.std * math.sqrt(n))

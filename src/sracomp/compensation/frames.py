"""Coordinate frame transformation (the paper's Section IV-B).

Frames: Σ_I Xsens world (Z up); Σ_H torso; Σ_B arm base; Σ_E end-effector; Σ_H,t0 the local home
frame, the torso frame recorded when the user stands at the working position.
Positions in m, velocities in m/s, quaternions ``(w, x, y, z)``.

Sign convention. The paper writes the home-frame displacement as "home minus current",
``Δp_H = R_I^{H,t0} (p_H,t0 - p_H,tk)``, and RJM feeds ``+K_P Δp_E`` back, which is stable only if
``Δp_E`` is also "home minus current". Its Eq. (delta-RE) for ``Δp_BE`` is printed "current minus
home"; summed as printed, ``Δp_E = Δp_B + Δp_BE`` would not vanish when the EE is held still. We
keep the paper's ``Δp_H`` and ``Δp_E = Δp_B + Δp_BE`` and write ``Δp_BE`` home-minus-current too, so
that every Δ here is the correction that brings the EE back to where it was at t0 (zero when it
is there). :func:`ee_displacement` gives the natural "current minus home" EE displacement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.spatial import (
    FloatArray,
    matrix_to_quat,
    quat_conjugate,
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
)


@dataclass(frozen=True)
class HomeFrame:
    """The local home frame Σ_H,t0 and the EE pose recorded with it.

    Attributes:
        t0: time of the recording (s).
        p_h0: torso position ``p_H,t0`` in Σ_I (m).
        r_i_h0: ``R_I^{H,t0}``, rotating Σ_I coordinates into Σ_H,t0 (the transpose of the torso
            orientation at t0).
        q_h0: torso orientation at t0, ``(w, x, y, z)``, Σ_H,t0 in Σ_I.
        p_e0_b: EE position ``p_E,t0^{B,t0}`` (m).
        q_e0_b: EE orientation ``Q_E,t0^{B,t0}`` ``(w, x, y, z)``.
    """

    t0: float
    p_h0: FloatArray
    r_i_h0: FloatArray
    q_h0: FloatArray
    p_e0_b: FloatArray
    q_e0_b: FloatArray

    @classmethod
    def capture(
        cls, t0: float, p_h: FloatArray, q_h: FloatArray, p_e_b: FloatArray, r_e_b: FloatArray
    ) -> HomeFrame:
        """Record Σ_H,t0 from a torso sample (``p_H`` m, ``q_H`` w,x,y,z) and the EE pose in Σ_B."""
        q_h = quat_normalize(q_h)
        return cls(
            t0=float(t0),
            p_h0=np.array(p_h, dtype=np.float64),
            r_i_h0=quat_to_matrix(q_h).T,
            q_h0=q_h,
            p_e0_b=np.array(p_e_b, dtype=np.float64),
            q_e0_b=matrix_to_quat(np.asarray(r_e_b)),
        )

    def rotation_since_home(self, q_h: FloatArray) -> FloatArray:
        """``R_H,tk^{H,t0}``: the current torso orientation expressed in Σ_H,t0."""
        return self.r_i_h0 @ quat_to_matrix(q_h)


def delta_p_h(home: HomeFrame, p_h: FloatArray) -> FloatArray:
    """Δp_H,tk^{H,t0} = R_I^{H,t0} (p_H,t0 − p_H,tk), in Σ_H,t0 (m). Paper Eq. for Δp_H."""
    return home.r_i_h0 @ (home.p_h0 - p_h)


def delta_p_b(
    home: HomeFrame, p_h: FloatArray, r_h: FloatArray | None, p_hb_h: FloatArray
) -> FloatArray:
    """Δp_B,tk^{H,t0} = R_I^{H,t0} (p_H,t0 + p_HB,t0 − p_H,tk − p_HB,tk), in Σ_H,t0 (m).

    ``p_HB`` is the mount offset in Σ_I: ``R_H p_HB^H``. With ``r_h=None`` the torso orientation is
    taken as unchanged since t0 (P1), so the offsets cancel and Δp_B = Δp_H (the paper's P2
    result).
    """
    dp = delta_p_h(home, p_h)
    if r_h is None:
        return dp
    r_h0 = home.r_i_h0.T
    return dp + home.r_i_h0 @ (r_h0 @ p_hb_h - r_h @ p_hb_h)


def v_b(home: HomeFrame, v_h: FloatArray) -> FloatArray:
    """v_B,tk^{H,t0} = v_H,tk^{H,t0} = R_I^{H,t0} v_H,tk (m/s), the base velocity in Σ_H,t0."""
    return home.r_i_h0 @ v_h


def delta_p_be(
    home: HomeFrame, p_e_b: FloatArray, r_hb: FloatArray, r_hk_h0: FloatArray | None = None
) -> FloatArray:
    """Δp_BE,tk^{H,t0} = R_B,t0^{H,t0} p_E,t0^{B,t0} − R_H,tk^{H,t0} R_B,tk^{H,tk} p_E,tk^{B,tk}.

    The paper's Eq. (delta-RE) with the home-minus-current sign of this module (see above), in
    Σ_H,t0 (m). ``r_hb`` is the mount rotation R_B^H (constant by P2); ``r_hk_h0`` the torso
    rotation since t0 (identity under P1 when ``None``).
    """
    current = r_hb @ p_e_b
    if r_hk_h0 is not None:
        current = r_hk_h0 @ current
    return r_hb @ home.p_e0_b - current


def delta_p_e(dp_b: FloatArray, dp_be: FloatArray) -> FloatArray:
    """Δp_E,tk^{H,t0} = Δp_B,tk^{H,t0} + Δp_BE,tk^{H,t0}: the EE position correction in Σ_H,t0."""
    return dp_b + dp_be


def ee_displacement(dp_e: FloatArray) -> FloatArray:
    """The EE displacement since t0 (current − home) in Σ_H,t0, i.e. ``−Δp_E``."""
    return -dp_e


def delta_q(q_e0_b: FloatArray, q_e_b: FloatArray) -> FloatArray:
    """ΔQ_E,tk^B = Q_E,t0^{B,t0} ⊗ (Q_E,tk^{B,tk})⁻¹ = {Δη, Δε}, sign-normalised to Δη ≥ 0.

    The orientation error of the paper's Eq. (ΔQ = Q_d ⊗ Q_c⁻¹), quaternions ``(w, x, y, z)``;
    its vector part Δε is expressed in Σ_B, so ``ω_E = K_O Δε`` turns the EE back to its t0
    orientation (Yuan's quaternion feedback).
    """
    dq = quat_multiply(q_e0_b, quat_conjugate(q_e_b))
    if dq[0] < 0.0:
        dq = -dq
    return dq


def base_jacobian_twist(v_b: FloatArray, w_b: FloatArray, p_be: FloatArray) -> FloatArray:
    """``J_B ẋ_B``: the EE twist (v, ω) the moving base alone causes (the paper's Eq. 2).

    ``J_B = [[E, −p̃_BE], [0, E]]``, so the linear part is ``v_B − p̃_BE ω_B = v_B + ω_B × p_BE``.
    ``v_B`` is the velocity of the base origin, ``p_BE`` the EE position relative to it, all in
    one frame (m/s, rad/s, m).
    """
    return np.concatenate((v_b + np.cross(w_b, p_be), w_b))


def ee_velocity_world(
    p_h: FloatArray,
    r_h: FloatArray,
    v_h: FloatArray,
    w_h: FloatArray,
    mount_p_hb: FloatArray,
    mount_r_hb: FloatArray,
    p_e_b: FloatArray,
    jac_b: FloatArray,
    qdot: FloatArray,
) -> FloatArray:
    """EE twist in Σ_I of the full floating-base model, ``ẋ_E = J_B ẋ_B + J_M θ̇`` (Eq. 1).

    The torso moves with ``v_h`` (its origin, m/s) and ``w_h`` (rad/s) in Σ_I; the base rides on
    it at ``p_hb`` (Σ_H) so ``v_B = v_H + ω × R_H p_HB``; ``J_M = diag(R_B, R_B) J_M^B``.
    """
    r_b = r_h @ mount_r_hb
    p_hb_i = r_h @ mount_p_hb
    v_b = v_h + np.cross(w_h, p_hb_i)
    p_be = r_b @ p_e_b
    arm = jac_b @ qdot
    twist = base_jacobian_twist(v_b, w_h, p_be)
    twist[:3] += r_b @ arm[:3]
    twist[3:] += r_b @ arm[3:]
    return twist


def delta_q_home(
    q_e0_b: FloatArray, q_e_b: FloatArray, q_hb: FloatArray, q_hk_h0: FloatArray
) -> FloatArray:
    """Orientation error of the EE in Σ_H,t0 when the torso has turned (P1 relaxed).

    Desired ``Q_HB ⊗ Q_E,t0^B``, current ``Q_H,tk^{H,t0} ⊗ Q_HB ⊗ Q_E,tk^B``; returns
    ``desired ⊗ current⁻¹`` (w, x, y, z, w ≥ 0) whose vector part is expressed in Σ_H,t0.
    """
    desired = quat_multiply(q_hb, q_e0_b)
    current = quat_multiply(q_hk_h0, quat_multiply(q_hb, q_e_b))
    return delta_q(desired, current)

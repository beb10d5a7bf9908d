"""Coordinate frame transformation (the paper's Section IV-B), as the control step computes it.

Frames: Σ_I Xsens world (Z up); Σ_H torso; Σ_B arm base; Σ_E end-effector; Σ_H,t0 the local home
frame, the torso frame recorded when the user stands at the working position.
Positions in m, velocities in m/s, quaternions ``(w, x, y, z)``.

Sign convention. The paper writes the home-frame displacement as "home minus current",
``Δp_H = R_I^{H,t0} (p_H,t0 - p_H,tk)``, and RJM feeds ``+K_P Δp_E`` back, which is stable only if
``Δp_E`` is also "home minus current". Its Eq. (delta-RE) for ``Δp_BE`` is printed "current minus
home"; summed as printed, ``Δp_E = Δp_B + Δp_BE`` would not vanish when the EE is held still. We
keep the paper's ``Δp_H`` and ``Δp_E = Δp_B + Δp_BE`` and write ``Δp_BE`` home-minus-current too, so
that every Δ here is the correction that brings the EE back to where it was at t0 (zero when it
is there).

The kernels :func:`correction` and :func:`base_twist` are the one implementation of these
formulas (numba-compiled, or plain Python with ``NUMBA_DISABLE_JIT=1``); the geometry record
(:func:`sracomp.compensation.state.geometry`) holds the home frame and the fixed transforms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.spatial import FloatArray, quat_normalize
from sracomp.spatial import matrix_to_quat as matrix_to_quat_np
from sracomp.spatial import quat_to_matrix as quat_to_matrix_np
from sracomp.spatial.kernels import matrix_to_quat, njit, qmul, qmul_conj, quat_to_matrix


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
            r_i_h0=quat_to_matrix_np(q_h).T,
            q_h0=q_h,
            p_e0_b=np.array(p_e_b, dtype=np.float64),
            q_e0_b=matrix_to_quat_np(np.asarray(r_e_b)),
        )


def set_geometry(g: np.record, r_hb: FloatArray, p_hb: FloatArray, r_root: FloatArray,
                 p_root: FloatArray) -> None:  # fmt: skip
    """Write the fixed transforms (mount, Σ_B in the URDF root) into a geometry record."""
    g.r_hb[:] = r_hb
    g.q_hb[:] = matrix_to_quat_np(np.asarray(r_hb))
    g.p_hb[:] = p_hb
    g.r_root[:] = r_root
    g.p_root[:] = p_root


def set_home(g: np.record, home: HomeFrame) -> None:
    """Write ``home`` into a geometry record."""
    g.r_i_h0[:] = home.r_i_h0
    g.p_h0[:] = home.p_h0
    g.q_h0[:] = home.q_h0
    g.p_e0[:] = home.p_e0_b
    g.q_e0[:] = home.q_e0_b


@njit
def correction(g, rotation, p_h, q_h, p_e, rot_e, dp_e, r_b0, d_eps, fw):
    """Δp_E (Σ_H,t0, m), R_B^{H,t0} and Δε (Σ_B) for the torso at (p_h, q_h) and the EE at
    (p_e, rot_e) in Σ_B. The paper's Section IV-B:

    * Δp_H = R_I^{H,t0} (p_H,t0 − p_H,tk);
    * Δp_B = Δp_H + p_HB − R_H,tk^{H,t0} p_HB (= Δp_H under P1, ``rotation`` 0: the torso
      orientation unchanged since t0 and R_H,tk^{H,t0} = E);
    * Δp_BE = R_HB p_E,t0 − R_H,tk^{H,t0} R_HB p_E,tk; Δp_E = Δp_B + Δp_BE;
    * ΔQ = Q_d ⊗ Q_c⁻¹ with Q_d = Q_HB ⊗ Q_E,t0 and Q_c = Q_H,tk^{H,t0} ⊗ Q_HB ⊗ Q_E,tk (Σ_H,t0;
      Q_d = Q_E,t0, Q_c = Q_E,tk in Σ_B under P1), sign-normalised to Δη ≥ 0; Δε its vector
      part, expressed in Σ_B.
    """
    for i in range(3):
        fw.f_tmp[i] = g.p_h0[i] - p_h[i]
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += g.r_i_h0[i, k] * fw.f_tmp[k]
        fw.f_dp_b[i] = acc  # Δp_H
    for i in range(3):
        a = 0.0
        b = 0.0
        for k in range(3):
            a += g.r_hb[i, k] * g.p_e0[k]
            b += g.r_hb[i, k] * p_e[k]
        fw.f_a3[i] = a  # R_HB p_E,t0
        fw.f_b3[i] = b  # R_HB p_E
    matrix_to_quat(rot_e, fw.f_qe)
    if rotation == 0:  # P1
        for i in range(3):
            dp_e[i] = fw.f_dp_b[i] + (fw.f_a3[i] - fw.f_b3[i])
            for j in range(3):
                r_b0[i, j] = g.r_hb[i, j]
        qmul_conj(g.q_e0, fw.f_qe, fw.f_dq)
        sign = -1.0 if fw.f_dq[0] < 0.0 else 1.0
        for i in range(3):
            d_eps[i] = sign * fw.f_dq[1 + i]
        return
    quat_to_matrix(q_h, fw.f_r_h)
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += g.r_i_h0[i, k] * fw.f_r_h[k, j]
            fw.f_r_hk[i, j] = acc  # R_H,tk^{H,t0}
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += fw.f_r_hk[i, k] * g.r_hb[k, j]
            r_b0[i, j] = acc  # R_B^{H,t0}
    for i in range(3):
        acc = 0.0
        acc2 = 0.0
        for k in range(3):
            acc += fw.f_r_hk[i, k] * g.p_hb[k]
            acc2 += fw.f_r_hk[i, k] * fw.f_b3[k]
        dp_e[i] = fw.f_dp_b[i] + (g.p_hb[i] - acc) + (fw.f_a3[i] - acc2)
    qmul(g.q_hb, g.q_e0, fw.f_des)
    matrix_to_quat(fw.f_r_hk, fw.f_q_hk)
    qmul(g.q_hb, fw.f_qe, fw.f_tmp4)
    qmul(fw.f_q_hk, fw.f_tmp4, fw.f_cur)
    qmul_conj(fw.f_des, fw.f_cur, fw.f_dq)
    sign = -1.0 if fw.f_dq[0] < 0.0 else 1.0
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += r_b0[k, i] * (sign * fw.f_dq[1 + k])
        d_eps[i] = acc


@njit
def base_twist(g, rotation, q_h, v_h, w_h, p_e, r_b0, v_b, w_b, fw):
    """The EE twist the moving base causes, to cancel, in Σ_B: the paper's J_B ẋ_B with the
    torso origin as the moving point — linear ``v_H + ω × p_HE`` (p_HE the EE from the torso
    origin), angular ``ω`` — both from Σ_I (v_h, w_h) into Σ_H,t0 then Σ_B. Under P1 the
    torso does not turn: ``v_B = R_B^{H,t0}ᵀ R_I^{H,t0} v_H`` and ω_B = 0.
    """
    v0 = fw.f_tmp
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += g.r_i_h0[i, k] * v_h[k]
        v0[i] = acc
    if rotation == 0:
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += r_b0[k, i] * v0[k]
            v_b[i] = acc
            w_b[i] = 0.0
        return
    w0 = fw.f_a3
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += g.r_i_h0[i, k] * w_h[k]
        w0[i] = acc
    quat_to_matrix(q_h, fw.f_r_h)
    lever = fw.f_dp_b
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += g.r_hb[i, k] * p_e[k]
        fw.f_b3[i] = g.p_hb[i] + acc  # p_HE in Σ_H,tk
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc2 = 0.0
            for m in range(3):
                acc2 += fw.f_r_h[k, m] * fw.f_b3[m]
            acc += g.r_i_h0[i, k] * acc2
        lever[i] = acc  # p_HE in Σ_H,t0
    lin0 = v0[0] + (w0[1] * lever[2] - w0[2] * lever[1])
    lin1 = v0[1] + (w0[2] * lever[0] - w0[0] * lever[2])
    lin2 = v0[2] + (w0[0] * lever[1] - w0[1] * lever[0])
    for i in range(3):
        v_b[i] = r_b0[0, i] * lin0 + r_b0[1, i] * lin1 + r_b0[2, i] * lin2
        w_b[i] = r_b0[0, i] * w0[0] + r_b0[1, i] * w0[1] + r_b0[2, i] * w0[2]

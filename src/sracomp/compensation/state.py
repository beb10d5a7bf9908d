"""The named containers of the control step: NumPy structured records.

Each container is a one-element structured array whose fields have names, units and shapes
(``state.p_last`` is the last accepted torso position, m) — names, not row numbers. The kernels
take the record (``arr[0]``) and read and write its fields in place. A record crosses into a
numba kernel as one pointer (about 0.3 µs), where a tuple of arrays would be unboxed array by
array (about 0.25 µs each, 20 µs for the step's hundred arrays): that is why records and not
namedtuples.

* :func:`params` / :func:`params_of` — the configuration (scalars and gains), read-only in the
  kernels, its layout generated from the options' declarations;
* :func:`geometry` — the home frame and the fixed transforms;
* :func:`ctrl_state` — what the step remembers between calls;
* :func:`estimator_state` — the torso estimator's filters;
* :func:`task` — one step's solver inputs in Σ_B (also read by HQP and Pink);
* :func:`work` — scratch, no meaning between calls.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from sracomp.compensation.body_step import BODY_HISTORY
from sracomp.compensation.keep_clear import MAX_BODY, MAX_LINKS, MAX_ROWS
from sracomp.compensation.limits import HEADROOM
from sracomp.compensation.options import ControllerConfig
from sracomp.motion.trajectory import BODY_SEGMENTS

F8, I8 = np.float64, np.int64
#: Entries of the velocity cross-check's ring (the last accepted samples).
VRING = 64


@functools.cache
def _dtype(fields: tuple[tuple, ...]) -> np.dtype:
    # One dtype object per layout: numba recognises a dtype it has seen by identity on its
    # fast dispatch path; an equal but new dtype object per controller costs ~6 µs a call.
    return np.dtype(list(fields))


def _record(fields: list[tuple]) -> np.recarray:
    """A one-element record array (attribute access: ``arr[0].field`` is a view)."""
    return np.zeros(1, dtype=_dtype(tuple(fields))).view(np.recarray)


def kernel_view(arr: np.recarray) -> np.ndarray:
    """The plain-ndarray view of a record array that the kernels take, with the one shared
    dtype object of its layout: numba's dispatcher then recognises the type on its fast path
    (a recarray, or a fresh dtype object, goes through ``typeof`` at ~100 µs per argument).
    With ``NUMBA_DISABLE_JIT=1`` the record array itself: plain Python needs its attribute
    access (``arr[0].field``)."""
    import numba

    if numba.config.DISABLE_JIT:
        return arr
    base = _dtype(tuple(tuple(f) if len(f) == 2 else (f[0], f[1], f[2])
                        for f in arr.dtype.descr))  # fmt: skip
    return arr.view(dtype=base, type=np.ndarray)


def _kernel_value(f: dataclasses.Field, config: ControllerConfig) -> object:
    """Option ``f``'s value as its kernel field holds it (its ``encode``; a bool as 0/1, a
    choice as its code: its position among the choices)."""
    value = getattr(config, f.name)
    encode, choices = f.metadata.get("encode"), f.metadata.get("choices")
    if encode is not None:
        return encode(value, config)
    if choices is not None:
        return choices.index(value)
    return int(value) if isinstance(value, bool) else value


#: The options the kernels read: ``(option field, kernel field name)`` in declaration order.
KERNEL_OPTIONS = tuple(
    (f, f.metadata["kernel"])
    for f in dataclasses.fields(ControllerConfig)
    if f.metadata.get("kernel")
)


def _kernel_dtype(value: object) -> tuple:
    if isinstance(value, np.ndarray):
        return (F8, value.shape)
    return (I8,) if isinstance(value, (int, np.integer)) else (F8,)


#: Kernel parameters that are facts of the controller rather than options (see
#: :func:`params_of`): the EE target is filled (pose-tracking solvers), the base frame is the
#: URDF root, the position bounds' headroom factor and RJM's auto-release hysteresis.
DERIVED_PARAMS = (("base_is_root", I8), ("needs_target", I8), ("headroom", F8),
                  ("switch_margin", F8))  # fmt: skip
#: RJM's automatic release switches axis when another is this many times better.
SWITCH_MARGIN = 1.2

#: The parameter record's layout, generated from :class:`ControllerConfig`'s declarations.
PARAM_FIELDS = [
    (name, *_kernel_dtype(_kernel_value(f, ControllerConfig()))) for f, name in KERNEL_OPTIONS
] + list(DERIVED_PARAMS)


def params() -> np.ndarray:
    """A zeroed parameter record (fill it with :func:`params_of`)."""
    return _record(PARAM_FIELDS)


def params_of(
    config: ControllerConfig, base_is_root: bool = False, needs_target: bool = False
) -> np.ndarray:
    """The kernels' parameter record of ``config`` (every option with a ``kernel`` field,
    written as declared) and the controller's facts (:data:`DERIVED_PARAMS`)."""
    arr = params()
    rec = arr[0]
    for f, name in KERNEL_OPTIONS:
        value = _kernel_value(f, config)
        if isinstance(value, np.ndarray):
            getattr(rec, name)[:] = value
        else:
            setattr(rec, name, value)
    rec.base_is_root, rec.needs_target = int(base_is_root), int(needs_target)
    rec.headroom, rec.switch_margin = HEADROOM, SWITCH_MARGIN
    return arr


def geometry() -> np.ndarray:
    """The home frame and fixed transforms: ``r_i_h0`` R_I^{H,t0}; ``p_h0`` (m, Σ_I) and
    ``q_h0`` the torso at homing; ``p_e0``, ``q_e0`` the EE in Σ_B at homing; ``r_hb``, ``q_hb``,
    ``p_hb`` the mount (R_B^H, its quaternion, Σ_B's origin in Σ_H, m); ``r_root``, ``p_root`` Σ_B
    in the URDF root (Pinocchio's frame). Quaternions w, x, y, z."""
    g = _record(
        [("r_i_h0", F8, (3, 3)), ("p_h0", F8, (3,)), ("q_h0", F8, (4,)), ("p_e0", F8, (3,)),
         ("q_e0", F8, (4,)), ("r_hb", F8, (3, 3)), ("q_hb", F8, (4,)), ("p_hb", F8, (3,)),
         ("r_root", F8, (3, 3)), ("p_root", F8, (3,))]
    )  # fmt: skip
    r = g[0]
    r["r_i_h0"] = np.eye(3)
    r["r_hb"] = np.eye(3)
    r["r_root"] = np.eye(3)
    for name in ("q_h0", "q_e0", "q_hb"):
        r[name][0] = 1.0
    return g


def ctrl_state(n: int) -> np.ndarray:
    """What the step remembers: the last accepted sample (``t_last`` its time stamp and
    ``a_last`` its arrival, s; ``p_last`` m; ``q_last`` w, x, y, z), the plausibility gate's
    run of rejections (``rej_since``: arrival of its first sample, s, −1 when none;
    ``need_home``: 1 once a re-homing is required), the home
    refinement (``refining``, count ``hn``, running sums ``hsp``, ``hsq``), the activation H,
    RJM's kept ``rows`` and whether the auto release has ``chosen``, and the last step's
    diagnostics: ``dp_e`` (Δp_E, Σ_H,t0, m), ``d_eps`` (Δε, Σ_B), ``sigma_min`` (σ_min of J_Mv,
    m/rad), ``raw`` (the solver's output before the clamp, rad/s); ``prev`` the command in force
    (rad/s), from which the acceleration limit counts; ``sat_left`` how much longer the bounded
    solver keeps K_P,sat (s); the velocity cross-check's ring of the last accepted samples
    (``vr_t`` s, ``vr_p`` m, ``vr_q`` w x y z, and ``vr_c`` / ``vr_cw`` the running integrals
    of the suit's linear (m) and angular (rad) velocity up to each; ``vr_n`` entries, ``vr_i``
    the next slot, ``vr_kind`` bit 1: linear, bit 2: angular velocities carried)."""
    return _record(
        [("t_last", F8), ("a_last", F8), ("p_last", F8, (3,)), ("q_last", F8, (4,)),
         ("rej_since", F8), ("need_home", F8), ("refining", F8), ("hn", F8),
         ("hsp", F8, (3,)), ("hsq", F8, (4,)), ("activation", F8, (n,)), ("rows", I8, (5,)),
         ("chosen", I8), ("dp_e", F8, (3,)), ("d_eps", F8, (3,)), ("sigma_min", F8),
         ("raw", F8, (n,)), ("prev", F8, (n,)), ("sat_left", F8),
         ("vr_t", F8, (VRING,)), ("vr_p", F8, (VRING, 3)), ("vr_c", F8, (VRING, 3)),
         ("vr_q", F8, (VRING, 4)), ("vr_cw", F8, (VRING, 3)), ("vr_n", I8), ("vr_i", I8),
         ("vr_kind", I8)]
    )  # fmt: skip


def estimator_state() -> np.ndarray:
    """The torso estimator: ``t`` the newest sample's time (s); ``p``, ``q``, ``v``, ``w``
    fd/sample's newest pose and velocities (m, w x y z, m/s, rad/s); ``q_ref`` the Kalman/IMM
    orientation reference; ``kx`` (filter, state, axis) and ``kp`` (filter, 3, 3) the Kalman
    filters of position (0) and rotation vector (1); ``mx`` (filter, mode, axis, state), ``mp``
    (…, 3, 3), ``mu`` (filter, mode, axis) the IMM's (mode 0 static, 1 moving); the online
    noise estimate: ``p_raw``, ``q_raw`` the newest raw sample, ``inc`` its last two increments
    (newest first; position m, then rotation rad), ``n_inc`` samples seen, ``var_pos`` (m²),
    ``var_rot`` (rad²) the estimated noise variances; the velocity channel's consistency with
    the poses: ``ch_raw`` the newest sample's channel (m/s, then rad/s), ``ch_has`` (linear,
    angular) whether it carried them, ``n_ch`` disagreements seen, ``var_ch`` their mean
    square less the poses' share (m²/s², rad²/s², per axis); ``vi`` (filter, axis) the strong
    tracking's mean square of the CA model's innovations (m², rad²; −1 before the first)."""
    st = _record(
        [("t", F8), ("p", F8, (3,)), ("q", F8, (4,)), ("v", F8, (3,)), ("w", F8, (3,)),
         ("q_ref", F8, (4,)), ("kx", F8, (2, 3, 3)), ("kp", F8, (2, 3, 3)),
         ("mx", F8, (2, 2, 3, 3)), ("mp", F8, (2, 2, 3, 3, 3)), ("mu", F8, (2, 2, 3)),
         ("p_raw", F8, (3,)), ("q_raw", F8, (4,)), ("inc", F8, (2, 6)), ("n_inc", F8),
         ("var_pos", F8), ("var_rot", F8), ("ch_raw", F8, (6,)), ("ch_has", I8, (2,)),
         ("n_ch", F8, (2,)), ("var_ch", F8, (2,)), ("vi", F8, (2, 3))]
    )  # fmt: skip
    st[0]["q"][0] = st[0]["q_ref"][0] = st[0]["q_raw"][0] = 1.0
    return st


def task(n: int, dt: float = 1.0 / 60.0) -> np.ndarray:
    """One step's solver inputs, all in Σ_B: ``jac`` J_M^B (6×n, linear rows first); ``v_b``,
    ``w_b`` the EE twist the moving base causes, to cancel (m/s, rad/s; w_b zero under P1);
    ``dp_e`` Δp_E home minus current (m); ``d_eps`` Δε; ``q`` the joints (rad); ``q_ref`` the
    posture at homing; ``lower``, ``upper`` joint velocity bounds for the step (rad/s);
    ``target_p``, ``target_rot`` where the EE must be at the end of the step (m, rotation);
    ``dt`` the control period (s)."""
    t = _record(
        [("jac", F8, (6, n)), ("v_b", F8, (3,)), ("w_b", F8, (3,)), ("dp_e", F8, (3,)),
         ("d_eps", F8, (3,)), ("q", F8, (n,)), ("q_ref", F8, (n,)), ("lower", F8, (n,)),
         ("upper", F8, (n,)), ("target_p", F8, (3,)), ("target_rot", F8, (3, 3)), ("dt", F8)]
    )  # fmt: skip
    r = t[0]
    r["lower"] = -np.inf
    r["upper"] = np.inf
    r["target_rot"] = np.eye(3)
    r["dt"] = dt
    return t


def guard(n: int) -> np.ndarray:
    """The wearer's clearance (:mod:`sracomp.compensation.keep_clear`), all in the URDF root
    frame (m): the chain's constant placements ``c_rot``, ``c_p`` (joint j's in its parent's
    frame; entry n the EE's in the last joint's), the joints' ``c_axis`` (their own frames) and
    ``c_pris`` (1: prismatic), ``origin`` Σ_B's origin; the body capsules ``b_a``, ``b_b``,
    ``b_r`` (``n_body`` of them: the ``n_static`` given, then the measured parts' slots), on
    where ``b_on``, their ends' velocities ``b_va``, ``b_vb`` (m/s), their ``b_group`` (one
    damper row per link and group: the head sweep's spheres share one), and the moved links
    ``l_start``, ``l_end`` (indices into ``pts``: 0 the base, j + 1 joint j, n + 1 the EE;
    ``n_links``) of radius ``l_r``, begun ``l_trim`` along them. The last step's: ``pts``,
    ``zw`` (joint axes), ``d_min`` with ``link_min`` and ``body_min``, the damper rows
    ``n_rows`` (``row_*``; ``row_b`` the yield's bounds before their escape is scaled), and the
    scratch of the filter and its QP."""
    rows = MAX_ROWS + 2 * n
    z3, z33 = (3,), (3, 3)
    gd = _record(
        [("c_rot", F8, (n + 1, 3, 3)), ("c_p", F8, (n + 1, 3)), ("c_axis", F8, (n, 3)),
         ("c_pris", I8, (n,)), ("origin", F8, z3),
         ("n_body", I8), ("b_a", F8, (MAX_BODY, 3)), ("b_b", F8, (MAX_BODY, 3)),
         ("b_r", F8, (MAX_BODY,)), ("b_on", I8, (MAX_BODY,)), ("b_va", F8, (MAX_BODY, 3)),
         ("b_vb", F8, (MAX_BODY, 3)), ("b_group", I8, (MAX_BODY,)), ("n_static", I8),
         ("n_links", I8),
         ("l_start", I8, (MAX_LINKS,)), ("l_end", I8, (MAX_LINKS,)), ("l_trim", F8, (MAX_LINKS,)),
         ("l_r", F8),
         ("ta", F8, z3),
         ("pts", F8, (n + 2, 3)), ("zw", F8, (n, 3)), ("fr", F8, z33), ("fr2", F8, z33),
         ("fr3", F8, z33), ("fo", F8, z3), ("wa", F8, z3), ("wb", F8, z3), ("nv", F8, z3),
         ("d_min", F8), ("link_min", I8), ("body_min", I8), ("n_rows", I8),
         ("row_d", F8, (MAX_ROWS,)), ("row_v", F8, (MAX_ROWS,)), ("row_b", F8, (MAX_ROWS,)),
         ("row_link", I8, (MAX_ROWS,)),
         ("row_body", I8, (MAX_ROWS,)),
         ("qc", F8, (rows, n)), ("qb", F8, (rows,)), ("qh", F8, (n, n)), ("qg", F8, (n,)),
         ("qx", F8, (n,)), ("q_best", F8, (n,)), ("qp_l", F8, (n, n)), ("qp_j", F8, (n, n)),
         ("qp_r", F8, (n, n)),
         ("qp_act", I8, (n,)), ("qp_u", F8, (n + 1,)), ("qp_d", F8, (n,)), ("qp_z", F8, (n,)),
         ("qp_rr", F8, (n,))]
    )  # fmt: skip
    r = gd[0]
    r["c_rot"][:] = np.eye(3)
    r["d_min"] = np.inf
    return gd


def body_state() -> np.ndarray:
    """The wearer's measured segments in the step (:mod:`sracomp.compensation.body_step`):
    constants ``max_speed`` (m/s, the envelope's v_max), ``k`` (the wearer's height over the
    reference), ``root_a``, ``root_c`` (Σ_H → URDF root, ``A x + c``), ``first`` (the guard's
    first measured slot) and ``replaces`` (standard capsule j replaced by measured slot i);
    the envelope's references ``g_ref`` (m, Σ_H), ``g_ref_a`` (s, arrival), ``g_has``,
    ``g_head``, ``g_head_seen`` (arrival, known); the velocity history ``h_t`` (s), ``h_e``
    (the parts' ends, m, root frame), a ring from ``h_start`` of ``h_n``; the pending sample's
    ``p_t``, ``p_arrival`` (s), ``p_head`` (its head measured) and its ``local``, ``r_head``,
    ``caps``; the guard's slots as kept (``k_*``); scratch ``r_h``, ``caps_h``, ``vel``."""
    m, z33 = len(BODY_SEGMENTS), (3, 3)
    bs = _record(
        [("max_speed", F8), ("k", F8), ("root_a", F8, z33), ("root_c", F8, (3,)),
         ("first", I8), ("replaces", I8, (MAX_BODY, m)),
         ("g_ref", F8, (m, 3)), ("g_ref_a", F8, (m,)), ("g_has", I8, (m,)),
         ("g_head", F8, z33), ("g_head_seen", F8, (2,)),
         ("h_t", F8, (BODY_HISTORY,)), ("h_e", F8, (BODY_HISTORY, m, 6)), ("h_start", I8),
         ("h_n", I8), ("pending", I8), ("p_t", F8), ("p_arrival", F8), ("p_head", I8),
         ("local", F8, (m, 3)), ("r_head", F8, z33), ("r_h", F8, z33), ("caps_h", F8, (m, 7)),
         ("caps", F8, (m, 7)), ("vel", F8, (m, 6)),
         ("k_on", I8, (MAX_BODY,)), ("k_a", F8, (MAX_BODY, 3)), ("k_b", F8, (MAX_BODY, 3)),
         ("k_r", F8, (MAX_BODY,)), ("k_va", F8, (MAX_BODY, 3)), ("k_vb", F8, (MAX_BODY, 3))]
    )  # fmt: skip
    bs[0]["g_head"][:] = np.eye(3)
    bs[0]["k"] = 1.0
    return bs


def work(n: int) -> np.ndarray:
    """Scratch of every stage (estimator, frames, solvers, step), one record."""
    m = max(n, 6)
    z3, z4, z33 = (3,), (4,), (3, 3)
    return _record(
        [  # estimator
            ("tmp4", F8, z4), ("phi", F8, z3), ("rate", F8, z3), ("omega", F8, z3),
            ("alpha", F8, z3), ("q_new", F8, z4), ("qm", F8, z33), ("xs", F8, z33),
            ("x_old", F8, (2, 3, 3)), ("p_old", F8, (2, 3, 3, 3)),
            # frames
            ("f_tmp", F8, z3), ("f_dp_b", F8, z3), ("f_a3", F8, z3), ("f_b3", F8, z3),
            ("f_qe", F8, z4), ("f_dq", F8, z4), ("f_r_h", F8, z33), ("f_r_hk", F8, z33),
            ("f_des", F8, z4), ("f_cur", F8, z4), ("f_q_hk", F8, z4), ("f_tmp4", F8, z4),
            # solvers
            ("rhs", F8, (6,)), ("s_rows", F8, (5, n)), ("u", F8, (6, 6)), ("s", F8, (6,)),
            ("v", F8, (m, 6)), ("xi0", F8, (n,)), ("wrows", F8, (3, n)), ("jx", F8, z3),
            ("back", F8, (n,)), ("sig3", F8, z3), ("h", F8, (n, n)), ("g", F8, (n,)),
            ("grad", F8, (n,)), ("kkt", F8, (n + 3, n + 3)), ("kkt_rhs", F8, (n + 3,)),
            ("kkt_sol", F8, (n + 3,)), ("fixed", I8, (n,)), ("free", I8, (n,)),
            ("lo_keep", F8, (n,)), ("hi_keep", F8, (n,)),
            # step
            ("now_p", F8, z3), ("now_q", F8, z4), ("vel", F8, z3), ("omg", F8, z3),
            ("nxt_p", F8, z3), ("nxt_q", F8, z4), ("nxt_v", F8, z3), ("st_tmp4", F8, z4),
            ("p_e", F8, z3), ("rot", F8, z33), ("r_b0", F8, z33), ("r_t", F8, z33),
            ("dp_t", F8, z3), ("de_t", F8, z3), ("qdot", F8, (n,)), ("lo_pv", F8, (n,)),
            ("hi_pv", F8, (n,)), ("shaped", F8, (n,)),
        ]
    )  # fmt: skip

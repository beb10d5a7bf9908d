"""The wearer's measured segments in the control step (issue 37): judged, made capsules and
written into the guard's slots by one numba kernel a sample, on the preallocated body record
(:func:`sracomp.compensation.state.body_state`).

With ``keep_clear``, a sample that carries the wearer's segments (:data:`~sracomp.motion.
trajectory.BODY_SEGMENTS`, m, Σ_I; the head's orientation w, x, y, z where measured) goes,
before the step's own stages, through :func:`measure_body_entry`:

1. the segments into Σ_H with the sample's own torso pose (:func:`~sracomp.body.measured.
   torso_local`);
2. the body's envelope (:func:`~sracomp.body.plausible.gate_plausible`) — a refused sample is
   refused like a torso jump, in the same run of rejections (the caller's REJECTED_JUMP);
3. the eight parts as capsules (:func:`~sracomp.body.measured.torso_capsules`), carried into
   the URDF root frame (:func:`~sracomp.compensation.keep_clear.caps_to_root`);
4. their ends' velocities over the last :data:`BODY_VELOCITY_WINDOW` s of followed samples
   (zero for the first, and where a part was not measured): a difference of two samples would
   pass the suit's rotation noise on (0.2° at half a metre: 1.7 mm a sample, 0.14 m/s at
   60 Hz);
5. the guard's slots kept (to put back) and written (:func:`~sracomp.compensation.keep_clear.
   put_slots`), in place of the standard body's guesses of the same parts.

After the step, :func:`settle_body_entry` either follows the sample (its parts join the
velocity history, its segments become the envelope's reference) or, when the step refused it,
puts the slots back: a sample the step refuses is never followed. Why a kernel: written with
numpy arrays these five stages cost 140–220 µs a sample (about 30 numpy calls on 8×3 arrays);
here they cost a few microseconds.
"""

from __future__ import annotations

import math

import numpy as np

from sracomp.body.keep_clear import KeepClear
from sracomp.body.measured import torso_capsules, torso_local
from sracomp.body.plausible import gate_accept, gate_plausible
from sracomp.compensation.keep_clear import (
    caps_to_root,
    clear_slots,
    put_slots,
    replaces_table,
    root_affine,
)
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial.kernels import njit

#: The measured parts' velocities are taken over this long (s; at most BODY_HISTORY samples
#: back): the suit's 0.2° rotation noise at half a metre gives 0.02 m/s over 0.1 s.
BODY_VELOCITY_WINDOW = 0.1
BODY_HISTORY = 64

#: :func:`measure_body_entry`'s outcomes: the parts are in the guard (pending the step), the
#: controller must re-home first, the segments are outside their envelope.
BODY_PENDING, BODY_NEEDS_HOME, BODY_IMPLAUSIBLE = 0, 1, 2


def set_body_state(bs: np.ndarray, arm: ArmModel, mount: Mount, body: KeepClear,
                   max_speed: float) -> None:  # fmt: skip
    """Fill the body record ``bs`` (:func:`sracomp.compensation.state.body_state`)'s constants
    for ``arm`` on ``mount`` keeping clear of ``body`` (its standard capsules come first in the
    guard, the measured slots after them), the envelope's v_max ``max_speed`` (m/s)."""
    r = bs[0]
    r["max_speed"] = float(max_speed)
    r["root_a"][:], r["root_c"][:] = root_affine(arm, mount)
    r["first"] = len(body.body)
    r["replaces"][:] = 0
    r["replaces"][: len(body.body)] = replaces_table(body, keep_sweep=True)


@njit
def _prune_history(bs, t):
    """Drop the history's entries older than the window before ``t``; all of them when its
    newest is not before ``t`` (a time stamp that does not advance: start over)."""
    if bs.h_n > 0 and bs.h_t[(bs.h_start + bs.h_n - 1) % BODY_HISTORY] >= t:
        bs.h_n = 0
    while bs.h_n > 0 and t - bs.h_t[bs.h_start] > BODY_VELOCITY_WINDOW:
        bs.h_start = (bs.h_start + 1) % BODY_HISTORY
        bs.h_n -= 1


@njit
def _velocities(bs, t):
    """The parts' ends' velocities (m/s) into ``bs.vel``: from the oldest entry in the window
    to the sample's ends ``bs.caps``; zero with no entry, and where either is not finite."""
    for i in range(bs.vel.shape[0]):
        for j in range(6):
            bs.vel[i, j] = 0.0
    if bs.h_n == 0:
        return
    t0 = bs.h_t[bs.h_start]
    old = bs.h_e[bs.h_start]
    for i in range(bs.vel.shape[0]):
        for j in range(6):
            v = (bs.caps[i, j] - old[i, j]) / (t - t0)
            bs.vel[i, j] = v if math.isfinite(v) else 0.0


@njit
def _copy_slots(on, r, a, b, va, vb, to_on, to_r, to_a, to_b, to_va, to_vb):
    """The body slots' fields (on, radius, ends, ends' velocities) copied into the others."""
    for i in range(on.shape[0]):
        to_on[i], to_r[i] = on[i], r[i]
        for j in range(3):
            to_a[i, j], to_b[i, j] = a[i, j], b[i, j]
            to_va[i, j], to_vb[i, j] = va[i, j], vb[i, j]


@njit
def _keep_slots(bs, gd):
    """The guard's body slots as they are, into ``bs.k_*`` (:func:`_put_back`)."""
    _copy_slots(gd.b_on, gd.b_r, gd.b_a, gd.b_b, gd.b_va, gd.b_vb,
                bs.k_on, bs.k_r, bs.k_a, bs.k_b, bs.k_va, bs.k_vb)  # fmt: skip


@njit
def _put_back(bs, gd):
    """The guard's body slots as :func:`_keep_slots` kept them."""
    _copy_slots(bs.k_on, bs.k_r, bs.k_a, bs.k_b, bs.k_va, bs.k_vb,
                gd.b_on, gd.b_r, gd.b_a, gd.b_b, gd.b_va, gd.b_vb)  # fmt: skip


@njit
def measure_body(bs, gd, cs, p, qh, seg, head_q, has_head, t, arrival):
    """Stages 1–5 of the module docstring for a sample with torso pose ``p`` (m, Σ_I), ``qh``
    (w, x, y, z), segments ``seg`` ((8, 3), m, Σ_I; NaN rows: not measured), the head's
    orientation ``head_q`` (w, x, y, z, Σ_I; read when ``has_head``), time stamp ``t`` and
    arrival ``arrival`` (s). ``cs``: the step's state (its re-home latch, and the start of a run
    of rejections, which the envelope judges from). Returns :data:`BODY_PENDING`,
    :data:`BODY_NEEDS_HOME` or :data:`BODY_IMPLAUSIBLE` (the guard untouched)."""
    if cs.need_home == 1.0:
        return BODY_NEEDS_HOME
    judged_at = cs.rej_since if cs.rej_since >= 0.0 else arrival
    torso_local(p, qh, seg, head_q, has_head, bs.local, bs.r_head, bs.r_h)
    if not gate_plausible(bs.g_ref, bs.g_ref_a, bs.g_has, bs.g_head, bs.g_head_seen,
                          bs.max_speed, bs.local, bs.r_head, has_head, judged_at):
        return BODY_IMPLAUSIBLE
    torso_capsules(bs.local, bs.r_head, bs.k, bs.caps_h)
    caps_to_root(bs.caps_h, bs.root_a, bs.root_c, bs.caps)
    _prune_history(bs, t)
    _velocities(bs, t)
    _keep_slots(bs, gd)
    put_slots(gd, bs.first, bs.replaces[: bs.first], bs.caps, bs.vel)
    bs.pending = 1
    bs.p_t, bs.p_arrival, bs.p_head = t, arrival, 1 if has_head else 0
    return BODY_PENDING


@njit
def measure_body_entry(bs, gd, cs, p, qh, seg, head_q, has_head, t, arrival):
    """:func:`measure_body` on the one-element record arrays."""
    return measure_body(bs[0], gd[0], cs[0], p, qh, seg, head_q, has_head, t, arrival)


@njit
def settle_body(bs, gd, refused):
    """After the step: a pending sample it followed (``refused`` False) adds its parts' ends to
    the velocity history and its segments (and head) to the envelope's references; one it
    refused puts the guard's slots back as they were."""
    if bs.pending == 0:
        return
    bs.pending = 0
    if refused:
        _put_back(bs, gd)
        return
    if bs.h_n == BODY_HISTORY:  # full: the oldest goes
        bs.h_start = (bs.h_start + 1) % BODY_HISTORY
        bs.h_n -= 1
    k = (bs.h_start + bs.h_n) % BODY_HISTORY
    bs.h_t[k] = bs.p_t
    for i in range(bs.caps.shape[0]):
        for j in range(6):
            bs.h_e[k, i, j] = bs.caps[i, j]
    bs.h_n += 1
    gate_accept(bs.g_ref, bs.g_ref_a, bs.g_has, bs.g_head, bs.g_head_seen, bs.local,
                bs.r_head, bs.p_head == 1, bs.p_arrival)  # fmt: skip


@njit
def settle_body_entry(bs, gd, refused):
    """:func:`settle_body` on the one-element record arrays."""
    settle_body(bs[0], gd[0], refused)


@njit
def forget_body_entry(bs, gd):
    """A sample without segments after samples with them: the velocity history forgotten and
    the standard body's guesses back in the guard (a source that stops measuring a part leaves
    no stale part behind)."""
    b = bs[0]
    b.h_n, b.h_start, b.pending = 0, 0, 0
    clear_slots(gd[0], b.first, b.caps.shape[0])


@njit
def reset_body_entry(bs):
    """At homing: the velocity history, the envelope's references and any pending sample
    forgotten."""
    b = bs[0]
    b.h_n, b.h_start, b.pending = 0, 0, 0
    for i in range(b.g_has.shape[0]):
        b.g_has[i] = 0
    b.g_head_seen[1] = 0.0

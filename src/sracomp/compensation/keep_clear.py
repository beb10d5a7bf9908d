"""The wearer's clearance in the control step: velocity dampers on the arm–body distances,
above the EE task (issue 37; beyond the paper).

For every link the joints move and every body capsule (both given in the URDF root frame; the
standard body rides on T8 with the arm's base, so it is still in that frame) the surface
distance d and its witness points come from the closed-form capsule distance
(:func:`sracomp.spatial.segments.capsule_distance`). A pair closer than the interaction
distance d_i is a constraint on the command (the velocity damper of B. Faverjon and P.
Tournassoud, ICRA 1987, as in mc_rtc's collision constraints):

    ḋ = nᵀ J_p(q) θ̇ ≥ −ξ (d − d_s) / (d_i − d_s)

with n the unit normal from the body's witness point to the link's, J_p the Jacobian of the
link's witness point p (revolute joint i: z_i × (p − o_i); prismatic: z_i; only the joints
before the link) and ξ (m/s) the approach speed allowed at d_i. Below the safety distance
d_s the bound is positive: the link must move away. The damper alone assumes the speed can
change at once; outside d_s the approach is also capped at what the arm can still brake from
before d_s, ḋ ≥ −√(2 β a_n (d − d_s)) with a_n = Σ_k |∂d/∂θ_k| a_k (the joints' acceleration
limits), and pairs up to :data:`BRAKE_RANGE` beyond d_i are constraints by that bound alone.
A measured body part moving at v_w enters as ḋ = nᵀ(J_p θ̇ − v_w); one closing in faster than
the link's best retreat Σ_k |∂d/∂θ_k| v_k is judged nearer by ``body_outrun_horizon`` times
the excess (:func:`_damper_row`). At most :data:`MAX_ROWS` pairs, the closest, are
constraints, one per link and body group (the head's sweep, one head in its possible poses,
is one group: :func:`body_groups`).

The filter (:func:`keep_clear`) leaves the command alone when the command the joint bounds
allow already meets every row — with no body part within d_i the command is exactly the
solver's. Otherwise it is the closest command, within the joint bounds of the step, that
meets them (:func:`sracomp.compensation.qp.dual_qp`), closest in the EE's own metric
``J_vᵀJ_v + w_O J_ωᵀJ_ω + εI``: the clearance comes first, the EE position second and its
orientation third. For the strict solvers (``ours``, ``hqp``, the oracles) that is level 1 of
their solve again with the dampers on top, when the solver's command met its task; for the
paper's methods and Pink it is the same constraint as a safety filter after their own solve
(in the joints' own metric instead, RJM drifted along the dampers on ``lr``: 313 mm). Where no
command within the bounds meets them (a body part closing faster than the arm can retreat),
each pair is asked for the most its row alone can get within the bounds — the arm yields as
fast as its limits allow; where those rows still conflict (links inside d_s with body parts on
two sides, the arm at rest), the largest share of their escape the bounds allow together
(:func:`_escape_share`), so the arm gains speed out step by step — and where even no escape
at all fails, or a body part inside d_s is still closing in (the wearer's hand), the arm
brakes to a stop. The joint limits stay
hard: every command is within the step's bounds.

The joints' frames come from the arm's constant joint placements (:meth:`~sracomp.kinematics.
arm.ArmModel.chain_geometry`), forward kinematics written here because the hot path needs
it: reading Pinocchio's joint placements back into Python costs 9–12 µs a step, the whole
chain here about 0.3 µs (the tests check it against Pinocchio's).
"""

from __future__ import annotations

import math

import numpy as np

from sracomp.body.keep_clear import KeepClear
from sracomp.body.measured import MEASURED_PARTS, replaced_parts
from sracomp.body.model import Capsule
from sracomp.compensation.codes import STATUS_BITS
from sracomp.compensation.qp import QP_OPTIMAL, TOL, dual_qp
from sracomp.errors import ConfigError
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial import as_f8
from sracomp.spatial.kernels import njit
from sracomp.spatial.segments import capsule_distance

#: Room in the guard record: body capsules, links, damper rows.
MAX_BODY, MAX_LINKS, MAX_ROWS = 48, 16, 8
#: Weights of the filter's metric: the EE orientation's (m²: 1 rad/s weighs as
#: 0.1 m/s) and the joints' own (m²/rad², a regulariser).
W_ORIENTATION, W_JOINTS = 0.01, 1e-4
CLEARANCE_HELD = STATUS_BITS["CLEARANCE_HELD"]
BODY_NEAR = STATUS_BITS["BODY_NEAR"]
#: A pair whose witness point the joints move less than this (m/rad, ‖∂d/∂θ‖) is placed by
#: the mount, not the controller (a point a few centimetres from a joint's axis): it is no
#: constraint — no command could meet it (``d_min`` still counts every pair).
MIN_LEVER = 0.02
#: Where the dampers cannot be met within the step's bounds, each pair is asked for the most
#: its row alone could get less this share of the row's span over the bounds (the rows
#: together must stay feasible). A share of the most (``best − 0.1 |best|``) let an arm
#: already closing in at its speed limit brake at a tenth of its acceleration: on walk.bvh,
#: 92 mm into the head.
YIELD_SLACK = 0.1
#: The share of a pair's best deceleration along its normal (Σ_k |∂d/∂θ_k| a_k, every
#: joint braking at once: an upper bound) the braking bound counts on.
BRAKE_SHARE = 0.5
#: Pairs this far (m) beyond d_i are rows too, bound by braking alone: a link closing in at
#: 0.8 m/s that can brake at 2 m/s² needs 0.16 m to get down to ξ.
BRAKE_RANGE = 0.15
#: A body part inside d_s moving at the arm faster than this (m/s) is closing in: where the
#: dampers cannot be met, the arm brakes to a stop rather than chase away from it (above the
#: measured parts' velocity noise, ~0.02 m/s; a hand reaching through: 0.5 m/s).
CLOSING_SPEED = 0.1
#: Bisections of the escape's share (:func:`_escape_share`): to 1/256 of it.
ESCAPE_SHARE_STEPS = 8
#: BODY_NEAR is said this far (m) inside d_s: from inside, the damper takes the link out to
#: d_s exponentially (ḋ ∝ d_s − d), and would never quite get there.
NEAR_SLACK = 1e-3


def set_guard(gd: np.ndarray, arm: ArmModel, mount: Mount, body: KeepClear) -> None:
    """Fill the guard record ``gd`` (:func:`sracomp.compensation.state.guard`) with the arm's
    chain and ``body``'s capsules and moved links, all in the URDF root frame (the body is
    given in Σ_H; Σ_B is at ``mount.p_hb`` turned by ``mount.r_hb``).

    Raises:
        ConfigError: more body capsules or links than the record holds.
    """
    slots = len(body.body) + len(MEASURED_PARTS)
    if slots > MAX_BODY or len(body.links) > MAX_LINKS:
        raise ConfigError(
            f"keep_clear holds at most {MAX_BODY - len(MEASURED_PARTS)} body capsules and "
            f"{MAX_LINKS} links, got {len(body.body)} and {len(body.links)}"
        )
    chain = arm.chain_geometry()
    gd.c_rot[:], gd.c_p[:] = chain.rot, chain.trans
    gd.c_axis[:], gd.c_pris[:] = chain.axis, chain.prismatic
    gd.origin[:] = arm.base_position_in_root()
    for i, cap in enumerate(body.body):
        gd.b_a[i], gd.b_b[i] = root_points(arm, mount, cap.a), root_points(arm, mount, cap.b)
        gd.b_r[i] = cap.radius
    gd.b_on[:slots] = 0
    gd.b_on[: len(body.body)] = 1
    gd.b_group[:slots] = body_groups(body.body, slots)
    gd.b_va[:], gd.b_vb[:] = 0.0, 0.0
    for i, link in enumerate(body.links):
        gd.l_start[i], gd.l_end[i] = link.start, link.end
        gd.l_trim[i] = body.radius if link.from_mount else 0.0
    gd.n_body, gd.n_links, gd.l_r = slots, len(body.links), body.radius
    gd.n_static = len(body.body)


def body_groups(body: list[Capsule], slots: int) -> np.ndarray:
    """Each body slot's damper group (:func:`_closest_pairs` keeps one row per link and group):
    the standard head's sweep spheres (:func:`~sracomp.body.model.head_sweep`) one group — they
    are one head in its possible poses, and eight rows of them would crowd out every other
    part near that link; every other capsule and measured slot its own."""
    groups = np.arange(slots, dtype=np.int64)
    sweep = [i for i, cap in enumerate(body) if cap.part == "head"]
    if sweep:
        groups[sweep] = sweep[0]
    return groups


def root_points(arm: ArmModel, mount: Mount, p_h: np.ndarray) -> np.ndarray:
    """Points ``p_h`` (…, 3; m) in Σ_H in the URDF root frame: Σ_B at ``mount.p_hb`` turned by
    ``mount.r_hb``, then the root's placement of Σ_B."""
    r_root, p_root = arm.base_rotation_in_root(), arm.base_position_in_root()
    return p_root + (np.asarray(p_h) - mount.p_hb) @ mount.r_hb @ r_root.T


def capsules_in_root(arm: ArmModel, mount: Mount, caps: np.ndarray) -> np.ndarray:
    """Capsule rows ``[a, b, radius]`` (…, 7; Σ_H, m) with their ends in the URDF root frame
    (:func:`root_points`, as the step's kernel :func:`caps_to_root` carries them)."""
    flat = as_f8(np.reshape(caps, (-1, 7)))
    out = np.empty_like(flat)
    caps_to_root(flat, *root_affine(arm, mount), out)
    return out.reshape(np.shape(caps))


def root_affine(arm: ArmModel, mount: Mount) -> tuple[np.ndarray, np.ndarray]:
    """:func:`root_points` as the affine map ``x_root = A x_H + c`` (A 3×3, c in m), read off
    it at the origin and the unit vectors: for the kernels, which carry the measured parts
    into the root frame each sample (:func:`sracomp.compensation.body_step`)."""
    pts = root_points(arm, mount, np.vstack((np.zeros(3), np.eye(3))))
    return np.ascontiguousarray((pts[1:] - pts[0]).T), np.ascontiguousarray(pts[0])


def replaces_table(body: KeepClear, keep_sweep: bool = False) -> np.ndarray:
    """``table[j, i]``: measured slot i (:data:`~sracomp.body.measured.MEASURED_PARTS`) stands
    in for the standard capsule j of ``body`` ((n_static, 8), int 0/1): the one rule,
    :func:`~sracomp.body.measured.replaced_parts`, asked for each slot alone. ``keep_sweep``
    (the controller's guard): the measured head joins the head's sweep instead of replacing
    it — the sweep is where the head can be next, the measured head where it is, and the
    working posture was chosen clear of the sweep; the clearance index, which reports the
    wearer's own head, replaces it."""
    alone = np.eye(len(MEASURED_PARTS), dtype=bool)
    table = np.array([[cap.part in replaced_parts(alone[i]) for i in range(len(MEASURED_PARTS))]
                      for cap in body.body], dtype=np.int64).reshape(len(body.body),
                                                                     len(MEASURED_PARTS))
    if keep_sweep:
        table[:, [i for i, (_, part, _) in enumerate(MEASURED_PARTS) if part == "head"]] = 0
    return table


@njit
def caps_to_root(caps, a, c, out):
    """Capsule rows ``caps`` ((k, 7): ``[a, b, radius]``, m, Σ_H) into ``out`` with their ends
    in the URDF root frame, ``A x + c`` (:func:`root_affine`); NaN stays NaN."""
    for s in range(caps.shape[0]):
        for e in (0, 3):
            for i in range(3):
                out[s, e + i] = (c[i] + a[i, 0] * caps[s, e] + a[i, 1] * caps[s, e + 1]
                                 + a[i, 2] * caps[s, e + 2])  # fmt: skip
        out[s, 6] = caps[s, 6]


@njit
def put_slots(gd, first, replaces, caps_root, velocity):
    """The measured parts into the guard record ``gd``'s slots from ``first`` on: each part of
    ``caps_root`` ((8, 7) rows ``[a, b, radius]`` in the URDF root frame, NaN where not
    measured) on, with its ends' velocities ``velocity`` ((8, 6), m/s), the others off; and
    each standard capsule j off where a measured slot i replaces it (``replaces[j, i]``,
    :func:`replaces_table`), on otherwise."""
    n_static = replaces.shape[0]
    for i in range(caps_root.shape[0]):
        have = True
        for j in range(7):
            have = have and math.isfinite(caps_root[i, j])
        row = first + i
        gd.b_on[row] = 1 if have else 0
        if not have:
            continue
        for j in range(3):
            gd.b_a[row, j] = caps_root[i, j]
            gd.b_b[row, j] = caps_root[i, 3 + j]
            gd.b_va[row, j] = velocity[i, j]
            gd.b_vb[row, j] = velocity[i, 3 + j]
        gd.b_r[row] = caps_root[i, 6]
    for j in range(n_static):
        on = 1
        for i in range(caps_root.shape[0]):
            if replaces[j, i] and gd.b_on[first + i]:
                on = 0
        gd.b_on[j] = on


@njit
def clear_slots(gd, first, n_measured):
    """No part measured: the measured slots off, the standard body's guesses back on."""
    for j in range(first):
        gd.b_on[j] = 1
    for i in range(n_measured):
        gd.b_on[first + i] = 0


@njit
def put_slots_entry(gd, first, replaces, caps_root, velocity):
    """:func:`put_slots` on the one-element guard record array."""
    put_slots(gd[0], first, replaces, caps_root, velocity)


class BodySlots:
    """The guard's measured-part slots, written per sample (:func:`put_slots`): for callers
    off the control step (the clearance index of a run's rows); the step writes them in its
    own kernel (:mod:`sracomp.compensation.body_step`).

    Args:
        guard: the guard record array's kernel view (:func:`~sracomp.compensation.state.
            kernel_view` of :func:`~sracomp.compensation.state.guard`), filled by
            :func:`set_guard` with ``body``.
        body: its standard capsules and links.
    """

    def __init__(self, guard: np.ndarray, body: KeepClear) -> None:
        self._gd = guard
        self.first = len(body.body)
        self._replaces = replaces_table(body)

    def put(self, caps_root: np.ndarray, velocity: np.ndarray) -> None:
        """The measured parts (``caps_root``: (8, 7) rows ``[a, b, radius]`` in the URDF root
        frame, NaN where not measured; ``velocity``: (8, 6) their ends' velocities, m/s)."""
        put_slots_entry(self._gd, self.first, self._replaces,
                  as_f8(caps_root), as_f8(velocity))  # fmt: skip


@njit
def _axis_rotation(axis, angle, out):
    """Rodrigues: the rotation by ``angle`` (rad) about the unit ``axis`` into ``out``."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    k = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + k * x * x, k * x * y - s * z, k * x * z + s * y
    out[1, 0], out[1, 1], out[1, 2] = k * x * y + s * z, c + k * y * y, k * y * z - s * x
    out[2, 0], out[2, 1], out[2, 2] = k * x * z - s * y, k * y * z + s * x, c + k * z * z


@njit
def chain_points(gd, q):
    """The base's origin, every joint's origin and the EE (``gd.pts``, m) and every joint's
    axis (``gd.zw``) in the URDF root frame at joints ``q`` (rad, or m for a prismatic joint):
    frame j = frame j−1 · placement j · motion of joint j (Pinocchio's convention)."""
    n = q.shape[0]
    rot, tmp, step = gd.fr, gd.fr2, gd.fr3
    o = gd.fo
    for i in range(3):
        o[i] = 0.0
        for k in range(3):
            rot[i, k] = 1.0 if i == k else 0.0
        gd.pts[0, i] = gd.origin[i]
    for j in range(n + 1):
        for i in range(3):  # placement j in the parent's frame
            acc = 0.0
            for k in range(3):
                acc += rot[i, k] * gd.c_p[j, k]
            o[i] += acc
        for i in range(3):
            for k in range(3):
                acc = 0.0
                for m in range(3):
                    acc += rot[i, m] * gd.c_rot[j, m, k]
                tmp[i, k] = acc
        for i in range(3):
            for k in range(3):
                rot[i, k] = tmp[i, k]
        if j == n:  # the EE frame
            for i in range(3):
                gd.pts[n + 1, i] = o[i]
            break
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += rot[i, k] * gd.c_axis[j, k]
            gd.zw[j, i] = acc
        if gd.c_pris[j] == 1:
            for i in range(3):
                o[i] += gd.zw[j, i] * q[j]
        else:
            _axis_rotation(gd.c_axis[j], q[j], step)
            for i in range(3):
                for k in range(3):
                    acc = 0.0
                    for m in range(3):
                        acc += rot[i, m] * step[m, k]
                    tmp[i, k] = acc
            for i in range(3):
                for k in range(3):
                    rot[i, k] = tmp[i, k]
        for i in range(3):
            gd.pts[j + 1, i] = o[i]


@njit
def _link_start(gd, lk):
    """Link ``lk``'s segment start into ``gd.ta`` (m): its start joint's origin, or one link
    radius along it where the mount places that origin (``l_trim``,
    :func:`sracomp.body.arm_shape.link_segment`)."""
    a, b = gd.pts[gd.l_start[lk]], gd.pts[gd.l_end[lk]]
    length = math.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2 + (b[2] - a[2]) ** 2)
    f = min(gd.l_trim[lk] / length, 1.0) if length > 0.0 else 0.0
    for i in range(3):
        gd.ta[i] = a[i] + f * (b[i] - a[i])
    return gd.ta


@njit
def _row_of_group(gd, nr, lk, group):
    """The row (of the first ``nr``) of link ``lk`` with a body capsule of ``group``, or −1."""
    for j in range(nr):
        if gd.row_link[j] == lk and gd.b_group[gd.row_body[j]] == group:
            return j
    return -1


@njit
def _closest_pairs(pr, gd):
    """Every moved link × body capsule: the smallest distance (``gd.d_min``, m, its link
    ``gd.link_min`` and body capsule ``gd.body_min``) and, sorted nearest first, the (at most
    MAX_ROWS) pairs closer than d_i + :data:`BRAKE_RANGE` (``gd.row_d``, ``gd.row_link``,
    ``gd.row_body``), one per link and body group (``gd.b_group``: the nearest of the head
    sweep's spheres, not eight of them).
    Returns their number."""
    nr = 0
    gd.d_min = math.inf
    for lk in range(gd.n_links):
        a = _link_start(gd, lk)
        b = gd.pts[gd.l_end[lk]]
        for k in range(gd.n_body):
            if gd.b_on[k] == 0:
                continue
            dist = capsule_distance(a, b, gd.l_r, gd.b_a[k], gd.b_b[k], gd.b_r[k], gd.wa,
                                    gd.wb)  # fmt: skip
            if dist < gd.d_min:
                gd.d_min, gd.link_min, gd.body_min = dist, lk, k
            if dist >= pr.d_i + BRAKE_RANGE or (nr == MAX_ROWS and dist >= gd.row_d[nr - 1]):
                continue
            same = _row_of_group(gd, nr, lk, gd.b_group[k])
            if same >= 0:  # one row per link and group: the nearer capsule keeps it
                if gd.row_d[same] <= dist:
                    continue
                for j in range(same, nr - 1):
                    gd.row_d[j] = gd.row_d[j + 1]
                    gd.row_link[j] = gd.row_link[j + 1]
                    gd.row_body[j] = gd.row_body[j + 1]
                nr -= 1
            i = min(nr, MAX_ROWS - 1)  # insertion, nearest first
            while i > 0 and gd.row_d[i - 1] > dist:
                gd.row_d[i] = gd.row_d[i - 1]
                gd.row_link[i] = gd.row_link[i - 1]
                gd.row_body[i] = gd.row_body[i - 1]
                i -= 1
            gd.row_d[i], gd.row_link[i], gd.row_body[i] = dist, lk, k
            nr = min(nr + 1, MAX_ROWS)
    return nr


@njit
def _pair_gradient(gd, lk, k, r, n):
    """The distance (m) of link ``lk`` from body capsule ``k`` and its gradient ∂d/∂θ into row
    ``r`` of ``gd.qc`` (m/rad; see the module docstring; zero where the normal is undefined,
    the two segments crossing)."""
    start = gd.l_start[lk]
    dist = capsule_distance(_link_start(gd, lk), gd.pts[gd.l_end[lk]], gd.l_r, gd.b_a[k],
                            gd.b_b[k], gd.b_r[k], gd.wa, gd.wb)  # fmt: skip
    nrm = 0.0
    for i in range(3):
        gd.nv[i] = gd.wa[i] - gd.wb[i]
        nrm += gd.nv[i] * gd.nv[i]
    nrm = math.sqrt(nrm)
    for i in range(3):
        gd.nv[i] = gd.nv[i] / nrm if nrm >= 1e-9 else 0.0
    p = gd.wa
    for j in range(n):
        if j >= start:  # joint j moves the links from its own origin's on (start > j)
            gd.qc[r, j] = 0.0
            continue
        z = gd.zw[j]
        if gd.c_pris[j] == 1:
            gd.qc[r, j] = z[0] * gd.nv[0] + z[1] * gd.nv[1] + z[2] * gd.nv[2]
            continue
        o = gd.pts[j + 1]
        lx, ly, lz = p[0] - o[0], p[1] - o[1], p[2] - o[2]
        vx = z[1] * lz - z[2] * ly  # z × (p − o)
        vy = z[2] * lx - z[0] * lz
        vz = z[0] * ly - z[1] * lx
        gd.qc[r, j] = vx * gd.nv[0] + vy * gd.nv[1] + vz * gd.nv[2]
    return dist


@njit
def _lever(gd, r, n):
    """‖row r of gd.qc‖ (m/rad)."""
    acc = 0.0
    for j in range(n):
        acc += gd.qc[r, j] * gd.qc[r, j]
    return math.sqrt(acc)


@njit
def _damper_row(pr, gd, lim, pair, r, n):
    """The damper of pair ``pair`` (of :func:`_closest_pairs`) as row ``r``: ``gd.qc[r] θ̇ ≥
    gd.qb[r]`` (see the module docstring). A measured part closing in at v along the normal
    faster than the link's best retreat r = Σ_k |∂d/∂θ_k| v_k (the joints' speed limits) is
    judged at d − T (v − r), T ``body_outrun_horizon`` (ISO/TS 15066's separation term v_h T,
    for the speed the arm cannot match). False if its normal is undefined (the two segments
    cross) or the joints hardly move its witness point (:data:`MIN_LEVER`)."""
    k = gd.row_body[pair]
    dist = _pair_gradient(gd, gd.row_link[pair], k, r, n)
    # a moving body part (measured): ḋ = nᵀ (J_p θ̇ − v_w), v_w its witness point's velocity
    a, b = gd.b_a[k], gd.b_b[k]
    ab2 = (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2 + (b[2] - a[2]) ** 2
    t = 0.0
    if ab2 > 1e-18:
        t = ((gd.wb[0] - a[0]) * (b[0] - a[0]) + (gd.wb[1] - a[1]) * (b[1] - a[1])
             + (gd.wb[2] - a[2]) * (b[2] - a[2])) / ab2  # fmt: skip
        t = min(max(t, 0.0), 1.0)
    toward = 0.0
    for i in range(3):
        toward += gd.nv[i] * ((1.0 - t) * gd.b_va[k, i] + t * gd.b_vb[k, i])
    # a part closing in faster than the link could ever retreat (its speed limits, every
    # joint at once: an upper bound) is judged nearer by what it gains over the horizon
    outrun = toward
    for j in range(n):
        outrun -= abs(gd.qc[r, j]) * lim[2, j]
    judged = dist - pr.outrun_t * max(outrun, 0.0)
    gd.qb[r] = -_approach_allowed(pr, gd, lim, r, n, judged) + toward
    gd.row_v[r] = toward
    return _lever(gd, r, n) >= MIN_LEVER


@njit
def _approach_allowed(pr, gd, lim, r, n, dist):
    """The speed (m/s) at which pair row ``r`` (its gradient in ``gd.qc[r]``) may close in at
    distance ``dist`` (m): the damper's ξ (d − d_s) / (d_i − d_s) (negative inside d_s: it
    must move away), and outside d_s no more than the arm can still brake from before d_s,
    √(2 β a_n (d − d_s)) with a_n = Σ_k |∂d/∂θ_k| a_k its deceleration along the normal (the
    joints' acceleration limits ``lim[3]``, rad/s²) and β :data:`BRAKE_SHARE` — the damper
    alone assumes the speed can change at once, and an arm arriving at its speed limit went
    through d_s (the braking bound of the joints' position limits, :mod:`~sracomp.
    compensation.limits`, applied to the distance)."""
    gap = dist - pr.d_s
    speed = pr.xi * gap / (pr.d_i - pr.d_s) if dist < pr.d_i else math.inf
    if gap <= 0.0:
        return speed
    a_n = 0.0
    for k in range(n):
        a_n += abs(gd.qc[r, k]) * lim[3, k]
    if math.isfinite(a_n) and a_n > 0.0:
        speed = min(speed, math.sqrt(2.0 * BRAKE_SHARE * a_n * gap))
    return speed


@njit
def pair_clearances(gd, qs, dist):
    """For every row of joints ``qs`` (rad) and every link × body capsule of ``gd`` (the first
    ``dist.shape[2]`` capsules: the given ones, then the measured slots): the surface distance
    into ``dist[row, link, capsule]`` (m; inf for a capsule that is off)."""
    n = qs.shape[1]
    capsules = min(gd.n_body, dist.shape[2])
    for row in range(qs.shape[0]):
        chain_points(gd, qs[row])
        for lk in range(gd.n_links):
            for k in range(capsules):
                if gd.b_on[k] == 0:
                    dist[row, lk, k] = math.inf
                    continue
                dist[row, lk, k] = _pair_gradient(gd, lk, k, 0, n)


@njit
def _metric(gd, task, n):
    """The filter's metric into ``gd.qh``: ``J_vᵀJ_v + w_O J_ωᵀJ_ω + εI`` (see the module
    docstring)."""
    jac = task.jac
    for i in range(n):
        for k in range(n):
            acc = W_JOINTS if i == k else 0.0
            for r in range(3):
                acc += jac[r, i] * jac[r, k] + W_ORIENTATION * jac[3 + r, i] * jac[3 + r, k]
            gd.qh[i, k] = acc


@njit
def _escape_share(gd, nr, m):
    """Rows that each ask for an escape (ḋ ≥ b > 0: links inside d_s) but cannot all have it
    within one step's bounds — from rest, the acceleration limit allows a few mm/s; two body
    parts on either side of a link ask for opposite joint motions — get the largest share
    λ ∈ [0, 1] of their escape that the bounds allow together (:data:`ESCAPE_SHARE_STEPS`
    bisections), the other rows kept: every link inside d_s still moves away or stays, none
    moves nearer, and the arm gains speed out step by step instead of braking to a stop for
    good (the Unitree Z1 sat at its working posture 32 mm from the head for a whole run).
    False (``gd.qx`` undefined) when even λ = 0, no escape at all, is not within the bounds."""
    for r in range(nr):
        gd.row_b[r] = gd.qb[r]
    lo, hi = 0.0, 1.0
    for it in range(ESCAPE_SHARE_STEPS + 1):
        share = 0.0 if it == 0 else 0.5 * (lo + hi)
        for r in range(nr):
            gd.qb[r] = share * gd.row_b[r] if gd.row_b[r] > 0.0 else gd.row_b[r]
        if dual_qp(gd.qh, gd.qg, gd.qc, gd.qb, m, gd.qx, gd) == QP_OPTIMAL:
            lo = share
            for k in range(gd.qx.shape[0]):
                gd.q_best[k] = gd.qx[k]  # the command of the largest share met so far
        elif it == 0:
            return False
        else:
            hi = share
    for k in range(gd.qx.shape[0]):
        gd.qx[k] = gd.q_best[k]
    return True


@njit
def keep_clear(pr, gd, task, lim, prev, dt, cmd):
    """The clearance filter on the command ``cmd`` (rad/s, in place; see the module
    docstring), within ``task.lower``–``task.upper``; ``prev`` the command in force (rad/s),
    ``lim`` the limits' rows (lower, upper, speed, acceleration), ``dt`` the period (s).
    Returns CLEARANCE_HELD when it changed the command, BODY_NEAR when a pair it constrains is
    closer than d_s (m, less :data:`NEAR_SLACK`). Where no command within the bounds makes the
    pairs retreat as the dampers ask, each is asked for as much as the bounds allow it alone
    (less :data:`YIELD_SLACK`): the arm yields within its limits; where those conflict, the
    pairs inside d_s get the largest share of their escape the bounds allow together
    (:func:`_escape_share`); where even that fails, or a body part inside d_s is still closing
    in (:data:`CLOSING_SPEED`), the command brakes to a stop (as :func:`~sracomp.compensation.
    limits.brake`): never pressing on, never chasing."""
    n = cmd.shape[0]
    if pr.keep_clear == 0 or gd.n_links == 0 or gd.n_body == 0:
        return 0
    chain_points(gd, task.q)
    pairs = _closest_pairs(pr, gd)
    bits = 0
    nr = 0
    for r in range(pairs):
        if _damper_row(pr, gd, lim, r, nr, n):
            if gd.row_d[r] < pr.d_s - NEAR_SLACK:
                bits = BODY_NEAR
            gd.row_d[nr] = gd.row_d[r]
            gd.row_link[nr], gd.row_body[nr] = gd.row_link[r], gd.row_body[r]
            nr += 1
    gd.n_rows = nr
    met = True
    for r in range(nr):  # does the command the bounds allow meet every row?
        acc = -gd.qb[r]
        for k in range(n):
            acc += gd.qc[r, k] * min(max(cmd[k], task.lower[k]), task.upper[k])
        met = met and acc >= -TOL
    if met:
        return bits
    _metric(gd, task, n)
    m = nr
    for k in range(n):  # the step's bounds as rows: θ̇_k ≥ lower_k, −θ̇_k ≥ −upper_k
        for sign in (1.0, -1.0):
            for i in range(n):
                gd.qc[m, i] = sign if i == k else 0.0
            gd.qb[m] = task.lower[k] if sign > 0.0 else -task.upper[k]
            m += 1
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc -= gd.qh[i, k] * cmd[k]
        gd.qg[i] = acc
    solved = dual_qp(gd.qh, gd.qg, gd.qc, gd.qb, m, gd.qx, gd) == QP_OPTIMAL
    closing = False  # a body part inside d_s still closing in: stop, do not chase it
    for r in range(nr):
        closing = closing or (gd.row_d[r] < pr.d_s and gd.row_v[r] > CLOSING_SPEED)
    if not solved and not closing:  # not that fast within the bounds: as fast as they allow
        for r in range(nr):
            best, worst = 0.0, 0.0  # the most and least ḋ the step's box allows this row
            for k in range(n):
                c = gd.qc[r, k]
                best += max(c * task.lower[k], c * task.upper[k])
                worst += min(c * task.lower[k], c * task.upper[k])
            gd.qb[r] = min(gd.qb[r], best - YIELD_SLACK * (best - worst) - 1e-9)
        solved = dual_qp(gd.qh, gd.qg, gd.qc, gd.qb, m, gd.qx, gd) == QP_OPTIMAL
        if not solved:
            solved = _escape_share(gd, nr, m)
    for k in range(n):
        if solved:
            x = gd.qx[k]
        else:  # not even that (the bounds of acceleration): brake
            v, a = prev[k], lim[3, k] * dt
            x = 0.0 if abs(v) <= a else v - math.copysign(a, v)
        cmd[k] = min(max(x, task.lower[k]), task.upper[k])
    return bits | CLEARANCE_HELD

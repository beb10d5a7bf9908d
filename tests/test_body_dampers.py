"""The wearer's clearance in the control step (``keep_clear``, issue 37): the dual QP against
SciPy, the chain's forward kinematics against Pinocchio, the dampers' distance gradient
against finite differences, the body carried into the URDF root by the mount, and the filter
in closed loop — a link driven at a body part stops short of it within the joint limits."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from conftest import SHARED, Constant, still
from sracomp.body.arm_shape import arm_links, arm_points
from sracomp.body.keep_clear import KeepClear
from sracomp.body.model import Capsule
from sracomp.compensation import state
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.compensation.keep_clear import (
    BRAKE_SHARE,
    MAX_BODY,
    MAX_ROWS,
    _closest_pairs,
    _damper_row,
    chain_points,
    pair_clearances,
    put_slots,
    root_points,
    set_guard,
)
from sracomp.compensation.qp import QP_INFEASIBLE, QP_OPTIMAL, dual_qp
from sracomp.errors import ConfigError
from sracomp.motion.trajectory import TorsoSample

DT = 1.0 / 60.0
ID = np.array([1.0, 0.0, 0.0, 0.0])


def _guard_qp(h, g, c, b):
    """:func:`dual_qp` with the guard record's scratch."""
    ws = state.kernel_view(state.guard(h.shape[0]))[0]
    x = np.zeros(h.shape[0])
    code = dual_qp(h, g, np.ascontiguousarray(c), np.ascontiguousarray(b), len(b), x, ws)
    return code, x


@pytest.mark.parametrize("seed", range(12))
def test_the_dual_qp_finds_scipys_optimum(seed):
    """Random strictly convex QPs (n = 6, 4–14 random rows, a box): the same optimum as
    SciPy's SLSQP from an independent start, every row met."""
    rng = np.random.default_rng(seed)
    n = 6
    a = rng.normal(size=(n, n))
    h = a @ a.T + 0.1 * np.eye(n)
    g = rng.normal(size=n)
    m = int(rng.integers(4, 15))
    c = rng.normal(size=(m, n))
    inside = rng.uniform(-0.5, 0.5, size=n)  # a point meeting every row: a feasible problem
    b = c @ inside - rng.uniform(0.0, 0.5, size=m)
    box = np.vstack((np.eye(n), -np.eye(n)))
    c_all, b_all = np.vstack((c, box)), np.concatenate((b, -np.ones(2 * n)))  # |x_k| ≤ 1
    code, x = _guard_qp(h, g, c_all, b_all)
    ref = minimize(lambda y: 0.5 * y @ h @ y + g @ y, np.zeros(n), jac=lambda y: h @ y + g,
                   constraints=[{"type": "ineq", "fun": lambda y: c_all @ y - b_all,
                                 "jac": lambda y: c_all}],
                   method="SLSQP", options={"ftol": 1e-12, "maxiter": 500})  # fmt: skip
    assert ref.success
    assert code == QP_OPTIMAL
    assert np.all(c_all @ x - b_all >= -1e-9)
    assert np.allclose(x, ref.x, atol=1e-5)


def test_the_dual_qp_says_when_no_point_meets_the_rows():
    h, g = np.eye(2), np.zeros(2)
    c = np.array([[1.0, 0.0], [-1.0, 0.0]])  # x0 ≥ 1 and x0 ≤ 0
    code, _ = _guard_qp(h, g, c, np.array([1.0, 0.0]))
    assert code == QP_INFEASIBLE


def _filled_guard(arm, mount, body, radius=0.04):
    """The guard record for ``body`` and the arm's moved links: (the kernels' view, the record
    with attribute access, the links)."""
    gd = state.guard(arm.n)
    links = [k for k in arm_links(arm) if not k.mount_placed]
    set_guard(gd[0], arm, mount, KeepClear(arm, mount, 0.05, body, links, radius))
    return state.kernel_view(gd)[0], gd[0], links


@pytest.mark.parametrize("name", ["gen3lite", "panda"])
def test_the_chain_places_joints_and_axes_as_pinocchio(name, gen3lite, panda, right_mount, rng):
    """The kernel's joint origins and EE against Pinocchio's FK, its joint axes against the
    angular rows of Pinocchio's EE Jacobian, over random joints."""
    arm = gen3lite if name == "gen3lite" else panda
    gd, rec, _ = _filled_guard(arm, right_mount, [])
    lo, hi = arm.limits.search_box()
    for _ in range(5):
        q = rng.uniform(lo, hi)
        chain_points(gd, q)
        assert np.allclose(rec.pts, arm_points(arm, q), atol=1e-12)
        assert np.allclose(rec.zw.T, arm.jacobian(q)[3:], atol=1e-12)


def test_the_dampers_gradient_is_the_distances_finite_difference(setup, rng):
    """∂d/∂θ of every link × probe pair (the rows' coefficients) against central differences
    of the distance, the arm placed by Pinocchio: a sign flip of the normal or the lever arm
    fails it."""
    arm, mount = setup.arm, setup.mount
    q = setup.q0
    pts_h = mount.p_hb + arm_points(arm, q) @ mount.r_hb.T
    probes = [Capsule(f"p{i}", "probe", c, c + rng.normal(scale=0.05, size=3), 0.03)
              for i, c in enumerate(pts_h[2:] + rng.normal(scale=0.08, size=(len(pts_h) - 2, 3)))]
    gd, rec, links = _filled_guard(arm, mount, probes)
    keep = KeepClear(arm, mount, 0.0, probes, links)
    n = arm.n
    dist = np.empty((1, len(links), len(probes)))
    pair_clearances(gd, q[None, :], dist)
    assert np.allclose(dist[0].ravel(), keep.distances(q), atol=1e-12)
    h = 1e-6
    fd = np.empty((len(links) * len(probes), n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        fd[:, k] = (keep.distances(q + e) - keep.distances(q - e)) / (2 * h)
    from sracomp.compensation.keep_clear import _pair_gradient

    chain_points(gd, q)
    for i in range(len(links)):
        for j in range(len(probes)):
            _pair_gradient(gd, i, j, 0, n)
            assert np.allclose(rec.qc[0], fd[i * len(probes) + j], atol=1e-6), (i, j)


@pytest.mark.parametrize("tilted", [False, True])
def test_the_body_reaches_the_root_frame_through_the_mount(setup, tilted):
    """A sphere at the EE, placed in Σ_H by the mount (p_hb + R_hb p_E): the EE link's
    distance is −(sphere + link radius), the segment through its centre — on the shoulder
    preset and on a mount tilted 30° about x and 20° about z (a flipped R_hb puts it
    elsewhere)."""
    from scipy.spatial.transform import Rotation

    from sracomp.kinematics.mount import Mount

    arm, mount = setup.arm, setup.mount
    if tilted:
        tilt = Rotation.from_euler("xz", [30.0, 20.0], degrees=True).as_matrix()
        mount = Mount(mount.p_hb, tilt, "custom")
    ee_h = mount.p_hb + mount.r_hb @ arm.fk(setup.q0)[0]
    gd, _, links = _filled_guard(arm, mount, [Capsule("probe", "probe", ee_h, ee_h, 0.02)])
    dist = np.empty((1, len(links), 1))
    pair_clearances(gd, setup.q0[None, :], dist)
    assert dist[0, -1, 0] == pytest.approx(-0.06, abs=1e-12)


def test_more_body_than_the_record_holds_is_refused(setup):
    body = [Capsule(str(i), "x", np.zeros(3), np.zeros(3), 0.01) for i in range(MAX_BODY + 1)]
    with pytest.raises(ConfigError, match="at most"):
        _filled_guard(setup.arm, setup.mount, body)


def pushed(setup, u, body, *, keep_clear=True, seconds=4.0, sample=still, **options):
    """Joints integrated under a Constant(u) solver behind the clearance filter, from q0, on
    the suit's samples ``sample(t)`` (a still torso); returns (commands, statuses, q rows, the
    controller)."""
    config = ControllerConfig(solver="hqp", dt=DT, keep_clear=keep_clear, **options)
    keep = KeepClear(setup.arm, setup.mount, 0.05, body,
                     [k for k in arm_links(setup.arm) if not k.mount_placed])  # fmt: skip
    c = CompensationController(setup.arm, setup.mount, config, body=keep)
    c.solver = Constant(u)
    q = setup.q0.copy()
    c.reset(sample(0.0), q)
    cmds, statuses, qs = [], [], [q.copy()]
    for k in range(1, int(seconds / DT)):
        out = c.step(sample(k * DT), q).copy()
        cmds.append(out)
        statuses.append(c.status)
        q = q + out * DT
        qs.append(q.copy())
    return np.array(cmds), statuses, np.array(qs), c


def probe_ahead(setup, u, gap):
    """A 3 cm sphere ``gap`` m (surface to surface) ahead of the EE along its velocity
    J_v u, and the EE link's index."""
    arm, mount = setup.arm, setup.mount
    v_h = mount.r_hb @ (arm.jacobian(setup.q0)[:3] @ u)
    ee_h = mount.p_hb + mount.r_hb @ arm.fk(setup.q0)[0]
    centre = ee_h + (gap + 0.03 + 0.04) * v_h / np.linalg.norm(v_h)
    return [Capsule("probe", "probe", centre, centre, 0.03)]


U = np.array([0.0, 0.3, -0.3, 0.0, 0.2, 0.0])  # rad/s


def _distances(setup, body, qs):
    gd, _, links = _filled_guard(setup.arm, setup.mount, body)
    dist = np.empty((len(qs), len(links), len(body)))
    pair_clearances(gd, np.ascontiguousarray(qs), dist)
    return dist.min(axis=(1, 2))


def test_the_heads_sweep_takes_one_damper_row_a_link_and_leaves_room_for_other_parts(setup):
    """Twelve head spheres (one head in its possible poses, as the standard sweep) 6 cm from
    the EE's link, and a probe 9 cm from it: the twelve head pairs are nearer than the probe's,
    yet the guard's rows — at most MAX_ROWS — hold one head row per link and the probe's pair.
    Eight rows of one sweep left a part beside it unguarded: on the real walker the EE link
    came to 15 mm of the shoulder support while its rows were the head's."""
    arm, mount, q = setup.arm, setup.mount, setup.q0
    ee_h = mount.p_hb + mount.r_hb @ arm.fk(q)[0]
    off = np.array([0.0, 0.0, 1.0])
    heads = [Capsule(f"head {i}", "head", c, c, 0.03)
             for i in range(12)
             for c in [ee_h + (0.04 + 0.03 + 0.06) * off + 1e-4 * i]]  # fmt: skip
    probe_c = ee_h - (0.04 + 0.03 + 0.09) * off
    body = [*heads, Capsule("probe", "probe", probe_c, probe_c, 0.03)]
    gd, rec, _ = _filled_guard(arm, mount, body)
    pr = state.kernel_view(state.params_of(ControllerConfig(dt=DT, keep_clear=True)))[0]
    chain_points(gd, q)
    n = _closest_pairs(pr, gd)
    rows = list(zip(rec.row_link[:n], rec.row_body[:n], strict=True))
    head_rows = [(lk, k) for lk, k in rows if k < len(heads)]
    assert len(head_rows) == len({lk for lk, _ in head_rows})  # one head row a link
    assert len(body) - 1 in {k for _, k in rows}  # the probe is guarded
    assert n <= MAX_ROWS and list(rec.row_d[:n]) == sorted(rec.row_d[:n])


def _row_of_moving_probe(setup, gap, speed, horizon):
    """The guard's one damper row for a 3 cm probe ``gap`` m ahead of the EE (a measured slot)
    closing in on it at ``speed`` m/s: (its bound qb, its gradient, the distance, the probe's
    speed along the row's normal, the options, the limit rows)."""
    arm, mount, q = setup.arm, setup.mount, setup.q0
    probe = probe_ahead(setup, U, gap)[0]
    gd, rec, _ = _filled_guard(arm, mount, [])
    slot = np.full((8, 7), np.nan)
    a, b = root_points(arm, mount, probe.a), root_points(arm, mount, probe.b)
    slot[0] = [*a, *b, probe.radius]
    chain_points(gd, q)
    ee = rec.pts[-1]
    toward = (ee - a) / np.linalg.norm(ee - a)  # from the probe to the EE: closing in
    vel = np.zeros((8, 6))
    vel[0] = [*(speed * toward), *(speed * toward)]
    put_slots(gd, 0, np.zeros((0, 8), dtype=np.int64), slot, vel)
    config = ControllerConfig(dt=DT, keep_clear=True, body_outrun_horizon=horizon)
    pr = state.kernel_view(state.params_of(config))[0]
    lim = np.vstack((arm.limits.lower, arm.limits.upper, arm.limits.velocity,
                     np.full(arm.n, 5.0)))  # fmt: skip
    assert _closest_pairs(pr, gd) >= 1
    assert _damper_row(pr, gd, lim, 0, 0, arm.n)
    v_n = float(rec.nv @ (speed * toward))  # its speed along the row's normal
    return float(rec.qb[0]), rec.qc[0, : arm.n].copy(), float(rec.row_d[0]), v_n, config, lim


@pytest.mark.parametrize("speed", [0.2, 3.0])
def test_a_part_closing_in_faster_than_the_link_can_retreat_is_judged_nearer(setup, speed):
    """The row's bound against its closed form: a part closing in at v is allowed the damper
    and braking speed at the distance d − T max(0, v − r), r = Σ_k |∂d/∂θ_k| v_k the link's
    best retreat, and the row is ḋ_arm ≥ v − allowed. At 0.2 m/s (slower than the EE link can
    retreat) that is the distance itself; at 3 m/s the row asks for more than the plain
    damper's (fails with the horizon ignored)."""
    qb, grad, d, v_n, config, lim = _row_of_moving_probe(setup, 0.12, speed, 0.5)
    assert v_n > 0.9 * speed  # closing in, nearly along the normal
    retreat = float(np.sum(np.abs(grad) * lim[2]))
    judged = d - config.body_outrun_horizon * max(v_n - retreat, 0.0)
    d_s, d_i = config.body_safety_distance, config.body_interaction_distance
    a_n = float(np.sum(np.abs(grad) * lim[3]))
    damper = config.body_damper_speed * (judged - d_s) / (d_i - d_s) if judged < d_i else np.inf
    brake = np.sqrt(2.0 * BRAKE_SHARE * a_n * (judged - d_s)) if judged > d_s else np.inf
    allowed = min(damper, brake) if judged > d_s else damper
    assert qb == pytest.approx(v_n - allowed, rel=1e-9)
    plain, *_ = _row_of_moving_probe(setup, 0.12, speed, 0.0)
    if v_n > retreat:
        assert qb > plain + 0.1  # judged nearer: it must retreat faster
    else:
        assert qb == pytest.approx(plain, rel=1e-12)


def test_a_link_driven_at_a_body_part_stops_short_of_it_within_the_limits(setup):
    """The EE driven at a probe 12 cm ahead for 4 s: without keep_clear it goes through
    (distance < 0); with it the distance never falls below d_s − 1 cm, the commands stay
    within the speed and acceleration limits, and the status says CLEARANCE_HELD."""
    body = probe_ahead(setup, U, 0.12)
    _, _, qs_off, _ = pushed(setup, U, body, keep_clear=False)
    assert _distances(setup, body, qs_off).min() < 0.0
    cmds, statuses, qs, c = pushed(setup, U, body)
    d = _distances(setup, body, qs)
    assert d.min() >= c.config.body_safety_distance - 0.01
    assert any(s & s.CLEARANCE_HELD for s in statuses)
    lim = c.limits
    assert np.all(np.abs(cmds) <= lim.velocity + 1e-12)
    acc = np.abs(np.diff(np.vstack((np.zeros(setup.arm.n), cmds)), axis=0)) / DT
    assert np.all(acc <= lim.acceleration + 1e-6)
    assert np.all((qs >= lim.lower) & (qs <= lim.upper))


def test_a_link_inside_the_safety_distance_moves_away(setup):
    """Homed 2 cm from the probe (inside d_s = 5 cm), asked to stand still: the arm moves
    the link out to d_s and says BODY_NEAR until it is there."""
    body = probe_ahead(setup, U, 0.02)
    _, statuses, qs, c = pushed(setup, np.zeros(setup.arm.n), body, seconds=3.0)
    d = _distances(setup, body, qs)
    assert d[0] == pytest.approx(0.02, abs=1e-3)
    assert statuses[0] & statuses[0].BODY_NEAR
    assert d[-1] >= c.config.body_safety_distance - 2e-3
    assert not statuses[-1] & statuses[-1].BODY_NEAR


def test_with_no_body_part_near_the_commands_are_todays(setup):
    """A probe 2 m away: the commands with keep_clear are the ones without, to the bit."""
    far = [Capsule("far", "probe", np.array([2.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0]), 0.1)]
    on, _, _, _ = pushed(setup, U, far, seconds=1.0)
    off, _, _, _ = pushed(setup, U, far, keep_clear=False, seconds=1.0)
    assert np.array_equal(on, off)


def test_a_link_arriving_too_fast_to_stop_in_time_brakes_at_the_acceleration_limit(setup):
    """Fast at the probe with a low acceleration limit (2 rad/s²): the dampers cannot be met
    within the bounds; the arm brakes, every change within aΔt, and never presses on
    through: the distance stays positive."""
    u = 3.0 * U
    body = probe_ahead(setup, u, 0.20)
    cmds, statuses, qs, _ = pushed(setup, u, body, max_acceleration=2.0, seconds=3.0)
    acc = np.abs(np.diff(np.vstack((np.zeros(setup.arm.n), cmds)), axis=0)) / DT
    assert np.all(acc <= 2.0 + 1e-6)
    assert any(s & s.CLEARANCE_HELD for s in statuses)
    assert _distances(setup, body, qs).min() > 0.0


def measured_sample(t: float, head: np.ndarray) -> TorsoSample:
    """A still torso at (0, 0, 1.3) m, identity, whose suit measures only the head, its C1 at
    ``head`` (Σ_I, m)."""
    from sracomp.motion.trajectory import BODY_SEGMENTS

    segments = np.full((len(BODY_SEGMENTS), 3), np.nan)
    segments[BODY_SEGMENTS.index("Head")] = head
    return TorsoSample(t, np.array([0.0, 0.0, 1.3]), ID.copy(), segments=segments)


def _head_rig(setup, gap):
    """The arm asked to stand still (hqp behind keep_clear, the moved links only) with the
    wearer's measured head ``gap`` m (surface) from the EE, coming from above and the left.
    Returns the controller, the moved links, the head centre's start (Σ_H), its unit
    direction towards the arm's outside, and ``sample(t, centre)``: the suit's sample with
    the head there."""
    from sracomp.body.model import HEAD_OFFSET

    arm, mount = setup.arm, setup.mount
    ee_h = mount.p_hb + mount.r_hb @ arm.fk(setup.q0)[0]
    outward = np.array([0.0, -0.6, 0.8])  # the head comes from above and the left
    outward /= np.linalg.norm(outward)
    start = ee_h + (gap + 0.095 + 0.04) * outward
    torso = np.array([0.0, 0.0, 1.3])
    config = ControllerConfig(solver="hqp", dt=DT, keep_clear=True)
    links = [k for k in arm_links(arm) if not k.mount_placed]
    c = CompensationController(arm, mount, config, body=KeepClear(arm, mount, 0.05, [], links))
    c.solver = Constant(np.zeros(arm.n))

    def sample(t, centre):
        return measured_sample(t, torso + centre - np.asarray(HEAD_OFFSET))

    c.reset(sample(0.0, start), setup.q0.copy())
    return c, links, start, outward, sample


def _head_distance(setup, links, centre, q):
    """The moved links' smallest surface distance (m) at ``q`` from a 9.5 cm head sphere at
    ``centre`` (Σ_H)."""
    gd, _, _ = _filled_guard(setup.arm, setup.mount, [Capsule("head", "head", centre, centre,
                                                              0.095)])  # fmt: skip
    dist = np.empty((1, len(links), 1))
    pair_clearances(gd, q[None, :], dist)
    return float(dist.min())



def test_a_measured_head_joins_the_heads_sweep_in_the_guard(setup):
    """The suit measures the head on the far side of the torso; the standard head (part
    "head", as its sweep) stands 12 cm ahead of the EE, which is driven at it for 4 s: the
    measured head is where the head is, the sweep where it can be next, so the arm still
    stops short of the sweep (≥ d_s − 1 cm). Replacing the sweep by the measured head let
    the arm chase into the head's reach on the real walker (34 mm from her head)."""
    body = [Capsule("head sweep", "head", cap.a, cap.b, cap.radius)
            for cap in probe_ahead(setup, U, 0.12)]  # fmt: skip
    c1 = np.array([-0.05, 0.10, 1.3 + 0.33])  # Σ_I: the torso at (0, 0, 1.3), unturned
    _, _, qs, c = pushed(setup, U, body, sample=lambda t: measured_sample(t, c1))
    gd = c._guard[0]
    assert gd.b_on[len(body)] == 1 and gd.b_on[0] == 1  # the measured head, the sweep kept
    assert _distances(setup, body, qs).min() >= c.config.body_safety_distance - 0.01


def test_a_measured_head_moving_into_the_arm_is_kept_out_by_its_own_velocity(setup):
    """The wearer's measured head (its sphere about C1 + the head's offset) driven at the EE
    link at 0.3 m/s for 2 s, the solver asking the arm to stand still: the dampers take the
    head's velocity into account (ḋ = nᵀ(J_p θ̇ − v_head)) and the link moves away, never
    nearer than d_s − 1 cm; within the speed and acceleration limits. The arm with the head's
    velocity ignored would let the head in (d_s − 0.1 × 0.3 / ξ = −5 cm at equilibrium)."""
    c, links, start, outward, sample = _head_rig(setup, 0.14)  # surface distance 14 cm
    q = setup.q0.copy()
    worst, prev = np.inf, np.zeros(setup.arm.n)
    for k in range(1, int(2.0 / DT)):
        centre = start - 0.3 * k * DT * outward
        out = c.step(sample(k * DT, centre), q).copy()
        assert not c.status.halted
        assert np.all(np.abs(out) <= c.limits.velocity + 1e-12)
        assert np.all(np.abs(out - prev) <= c.limits.acceleration * DT + 1e-9)
        prev = out
        q = q + out * DT
        worst = min(worst, _head_distance(setup, links, centre, q))
    assert worst >= c.config.body_safety_distance - 0.01


def test_a_source_that_stops_measuring_the_head_leaves_no_stale_head_and_bad_segments_stop(setup):
    """keep_clear with a measured head, then samples without segments: the standard body's
    guesses are back (no stale measured head in the guard); segments of the wrong shape are
    refused like any malformed sample (a controlled stop, INVALID_INPUT)."""
    arm, mount = setup.arm, setup.mount
    links = [k for k in arm_links(arm) if not k.mount_placed]
    probe = Capsule("probe", "probe", np.array([2.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0]), 0.1)
    config = ControllerConfig(solver="hqp", dt=DT, keep_clear=True)
    c = CompensationController(arm, mount, config, body=KeepClear(arm, mount, 0.05, [probe], links))
    c.solver = Constant(np.zeros(arm.n))
    q = setup.q0.copy()
    head = np.array([0.0, 0.0, 1.3]) + np.array([0.3, -0.2, 0.3])
    c.reset(measured_sample(0.0, head), q)
    c.step(measured_sample(DT, head), q)
    gd = c._guard[0]
    assert gd.b_on[1] == 1  # the measured head's slot (after the one given capsule)
    c.step(still(2 * DT), q)
    assert gd.b_on[1] == 0 and gd.b_on[0] == 1
    bad = measured_sample(3 * DT, head)
    bad.segments = bad.segments[:5]
    c.step(bad, q)
    assert c.status & c.status.INVALID_INPUT and c.status.halted


def _measured(t: float, segments: dict, head_q: np.ndarray | None = None) -> TorsoSample:
    """A still torso at (0, 0, 1.3) m, identity, whose suit measures ``segments`` (name →
    origin in Σ_I) and, if given, the head's orientation."""
    from sracomp.motion.trajectory import BODY_SEGMENTS

    seg = np.full((len(BODY_SEGMENTS), 3), np.nan)
    for name, p in segments.items():
        seg[BODY_SEGMENTS.index(name)] = p
    return TorsoSample(t, np.array([0.0, 0.0, 1.3]), ID.copy(), segments=seg, head_q=head_q)


def _standing_still(setup, samples, parts):
    """The arm asked to stand still (hqp behind keep_clear, the moved links only) while the
    suit measures ``samples``; ``parts(k)`` the body capsules (Σ_H) at step k for the
    distance. Returns the commands, statuses, smallest distance per step, the controller."""
    arm, mount = setup.arm, setup.mount
    config = ControllerConfig(solver="hqp", dt=DT, keep_clear=True)
    links = [k for k in arm_links(arm) if not k.mount_placed]
    c = CompensationController(arm, mount, config, body=KeepClear(arm, mount, 0.05, [], links))
    c.solver = Constant(np.zeros(arm.n))
    q = setup.q0.copy()
    c.reset(samples[0], q)
    cmds, statuses, dists = [], [], []
    for k in range(1, len(samples)):
        out = c.step(samples[k], q).copy()
        assert not c.status.halted
        cmds.append(out)
        statuses.append(c.status)
        q = q + out * DT
        gd, _, _ = _filled_guard(arm, mount, parts(k))
        dist = np.empty((1, len(links), len(parts(k))))
        pair_clearances(gd, q[None, :], dist)
        dists.append(float(dist.min()))
    return np.array(cmds), statuses, np.array(dists), c


def _within_limits(cmds, c):
    assert np.all(np.abs(cmds) <= c.limits.velocity + 1e-12)
    acc = np.abs(np.diff(np.vstack((np.zeros(cmds.shape[1]), cmds)), axis=0)) / DT
    assert np.all(acc <= c.limits.acceleration + 1e-6)


def test_the_head_turning_into_the_arm_at_90_deg_per_s_is_kept_out(setup):
    """The measured head (its sphere about C1 + R_head · the head's offset) turned at 90°/s
    about C1 for 1.2 s (108°, within the neck's range the body's envelope admits), its centre
    swinging at the EE link from 9 cm away: the link never comes nearer than d_s − 1 cm, within
    the speed and acceleration limits. The same turn with the arm standing still would reach
    the link (its circle passes 1.7 cm inside the link's surface)."""
    from sracomp.body.model import HEAD_OFFSET
    from sracomp.spatial import quat_from_rotvec, quat_to_matrix

    arm, mount = setup.arm, setup.mount
    ee_h = mount.p_hb + mount.r_hb @ arm.fk(setup.q0)[0]
    off = np.asarray(HEAD_OFFSET)
    radius = float(np.linalg.norm(off))
    beta = np.radians(100.0)  # from C1 to the EE: 100° from the head's offset, to its right
    toward = np.cos(beta) * off / radius + np.sin(beta) * np.array([0.0, -1.0, 0.0])
    c1 = ee_h - 0.20 * toward
    axis = np.cross(off, toward)
    axis /= np.linalg.norm(axis)  # turning about it swings the centre towards the EE
    torso = np.array([0.0, 0.0, 1.3])
    rate = np.radians(90.0)
    steps = int(1.2 / DT)
    turns = [quat_from_rotvec(axis * rate * k * DT) for k in range(steps)]
    samples = [_measured(k * DT, {"Head": torso + c1}, turns[k]) for k in range(steps)]
    swing = [c1 + quat_to_matrix(q) @ off for q in turns]
    closest = min(np.linalg.norm(s - ee_h) for s in swing)
    assert closest < 0.095 + 0.04  # standing still, the head would reach the EE link
    assert np.linalg.norm(swing[0] - ee_h) - 0.135 > 0.09 and radius > 0.05

    def parts(k):
        return [Capsule("head", "head", swing[k], swing[k], 0.095)]

    cmds, statuses, dists, c = _standing_still(setup, samples, parts)
    assert dists.min() >= c.config.body_safety_distance - 0.01
    assert any(s & s.CLEARANCE_HELD for s in statuses)
    _within_limits(cmds, c)


def test_the_wearers_hand_swept_through_the_forearm_makes_the_arm_yield(setup):
    """The measured right hand (wrist → one hand length on) swept at 0.5 m/s straight through
    the EE link of an arm asked to stand still (which the hand would pass through, 7 cm deep):
    the arm yields — the link never nearer the hand than d_s − 1 cm —, within its speed and
    acceleration limits, the status saying CLEARANCE_HELD; never halted."""
    from sracomp.body.measured import measured_capsules

    arm, mount = setup.arm, setup.mount
    ee_h = mount.p_hb + mount.r_hb @ arm.fk(setup.q0)[0]
    torso = np.array([0.0, 0.0, 1.3])
    sweep = np.array([0.0, 1.0, 0.0])  # across the EE, from its right to its left
    steps = int(1.2 / DT)
    wrist = [ee_h + (-0.30 + 0.5 * k * DT) * sweep + np.array([0.0, 0.0, 0.05])
             for k in range(steps)]  # fmt: skip
    elbow = [w + np.array([0.0, 0.0, 0.25]) for w in wrist]  # the hand points down
    samples = [_measured(k * DT, {"RightForeArm": torso + elbow[k], "RightHand": torso + wrist[k]})
               for k in range(steps)]  # fmt: skip

    def parts(k):
        caps = measured_capsules(torso, ID, samples[k].segments)
        hand = caps[4]
        return [Capsule("hand", "arms", hand[:3], hand[3:6], hand[6])]

    still_q = np.array([setup.q0])
    gd, _, links = _filled_guard(arm, mount, [])
    standing = []
    for k in range(1, steps):
        gd, _, _ = _filled_guard(arm, mount, parts(k))
        dist = np.empty((1, len(links), 1))
        pair_clearances(gd, still_q, dist)
        standing.append(float(dist.min()))
    assert min(standing) < 0.0  # the hand goes through the link of an arm standing still
    cmds, statuses, dists, c = _standing_still(setup, samples, parts)
    assert any(s & s.CLEARANCE_HELD for s in statuses)
    assert dists.min() >= c.config.body_safety_distance - 0.01  # yielded in time: d_s held
    _within_limits(cmds, c)


@pytest.mark.parametrize("method", ["ours", "rjm"])
def test_an_arm_chasing_out_of_reach_at_its_limits_keeps_clear_of_the_real_walker(method):
    """../shared/fixtures/real/walk.bvh: the walker leaves the arm's reach (86 % of the take),
    so the arm chases the EE at its speed limits past the measured head and arms. Where the
    dampers cannot be met within the step's bounds it must brake as hard as they allow: every
    link the joints move stays ≥ 5 cm from the head and ≥ d_s − 1 cm from every other part.
    Asking each row for 10 % less than its best ḋ let an arm closing in brake at a tenth of
    its acceleration (−92 mm in the head); guarding the measured head alone let the arm chase
    into the head's reach beside it, where a nod closed in faster than the link could retreat
    (34 mm): the guard keeps the head's sweep too."""
    from sracomp.app.options import RobotOptions
    from sracomp.app.setup import build_setup
    from sracomp.evaluation.experiments import run_take
    from sracomp.io.recordings import load_recording

    setup = build_setup(RobotOptions(clearance="0.08"), say=lambda _: None, warm=False)
    traj, _ = load_recording(str(SHARED / "fixtures" / "real" / "walk.bvh"), "T8")
    rec = run_take(setup, method, traj)
    assert rec.reach is not None and rec.reach.fraction_out > 0.5  # it does chase
    moved = [c for c in rec.clearance if not c.mount_placed]
    assert {c.part for c in moved} >= {"head", "arms"}  # the take's own head and arms
    assert min(c.distance for c in moved if c.part == "head") >= 0.05, moved
    worst = min(moved, key=lambda c: c.distance)
    assert worst.distance >= setup.controller.body_safety_distance - 0.01, worst
    res = rec.result
    assert np.all(np.abs(res.qdot) <= res.limits.velocity + 1e-9)
    assert np.all((res.q >= res.limits.lower - 1e-9) & (res.q <= res.limits.upper + 1e-9))


@pytest.mark.parametrize("method", ["ours", "rjm"])
def test_the_arm_chasing_past_the_real_walker_never_touches_her_in_mujoco(method):
    """../shared/fixtures/real/walk.bvh in MuJoCo, the wearer's geoms following her measured
    head, neck and arms: no contact step. Her right forearm swings in at 1.3–1.6 m/s relative
    to the torso, faster than the wrist link can retreat; judged at the distance it would
    still gain over body_outrun_horizon, the arm gets out of its way (ours touched her for
    0.04 s with the horizon 0, 0.06 s at 0.1 s)."""
    from sracomp.app.options import RobotOptions
    from sracomp.app.setup import build_setup
    from sracomp.evaluation.experiments import run_take
    from sracomp.io.recordings import load_recording

    setup = build_setup(RobotOptions(clearance="0.08"), say=lambda _: None, warm=False)
    traj, _ = load_recording(str(SHARED / "fixtures" / "real" / "walk.bvh"), "T8")
    rec = run_take(setup, method, traj, engine="mujoco")
    assert rec.result.meta["contacts"]["steps"] == 0


def test_a_head_closing_in_fast_is_acted_on_before_the_interaction_distance(setup):
    """The measured head driven at the EE link at 1 m/s from 30 cm (surface), stopping 5 cm
    short of where the link stands: the arm must start to move away before the head is
    within d_i — its approach capped at what it can still brake from before d_s,
    √(2 β a_n (d − d_s)) — and keeps ≥ d_s − 1 cm, within its limits. The damper alone
    (linear in d, nothing beyond d_i) first acts at d_i."""
    c, links, start, outward, sample = _head_rig(setup, 0.30)
    config = c.config
    q = setup.q0.copy()
    worst, held_beyond, prev = np.inf, False, np.zeros(setup.arm.n)
    for k in range(1, int(1.5 / DT)):
        centre = start - min(1.0 * k * DT, 0.25) * outward
        out = c.step(sample(k * DT, centre), q).copy()
        assert np.all(np.abs(out - prev) <= c.limits.acceleration * DT + 1e-9)
        prev = out
        commanded_at = _head_distance(setup, links, centre, q)  # where the arm stood
        if c.status & c.status.CLEARANCE_HELD and commanded_at > config.body_interaction_distance:
            held_beyond = True
        q = q + out * DT
        worst = min(worst, _head_distance(setup, links, centre, q))
    assert held_beyond
    assert worst >= config.body_safety_distance - 0.01

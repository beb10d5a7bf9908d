"""The wearer's body as capsules and the clearance to the arm: the closed-form capsule distance
against coal (Pinocchio's collision library) and a brute-force search, the standard body's
proportions, the body carried by the torso's pose, the arm's links."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from conftest import SHARED
from sracomp.body.arm_shape import MOUNT_SWING, arm_links, arm_points
from sracomp.body.clearance import clearances, link_capsules
from sracomp.body.model import Capsule, head_sweep, in_world, standard_body
from sracomp.compensation.clearance import run_clearance
from sracomp.errors import ConfigError
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial.segments import capsule_distance, segment_params

coal = pytest.importorskip("coal")

point = st.tuples(*[st.floats(-0.5, 0.5) for _ in range(3)]).map(np.array)
radius = st.floats(0.0, 0.1)


def _coal_shape(a: np.ndarray, b: np.ndarray, r: float):
    """The capsule as coal's (a capsule along z, centred; a sphere when a = b) and its pose."""
    d = b - a
    length = float(np.linalg.norm(d))
    centre = (a + b) / 2.0
    if length < 1e-9:
        return coal.Sphere(r), coal.Transform3s(np.eye(3), centre)
    z = d / length
    # a frame whose third axis is z, built directly: SciPy's align_vectors is ill-posed for a
    # z (anti)parallel to the reference (hypothesis found one: a segment along −z whose y was
    # 3e-163 got a pose 7 mm off)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    rot = np.column_stack((x, np.cross(z, x), z))
    return coal.Capsule(r, length), coal.Transform3s(rot, centre)


def _brute_segment_distance(a0, a1, b0, b1, n=201) -> float:
    s = np.linspace(0.0, 1.0, n)
    pa = a0 + s[:, None] * (a1 - a0)
    pb = b0 + s[:, None] * (b1 - b0)
    return float(np.min(np.linalg.norm(pa[:, None, :] - pb[None, :, :], axis=2)))


@settings(max_examples=300, deadline=None)
@given(point, point, radius, point, point, radius)
@example(np.zeros(3), np.zeros(3), 0.0, np.array([0.0, 0.0, -0.125]),
         np.array([0.0, 3.433890487495478e-163, -0.25]), 0.0)  # along −z: the frame above
def test_capsule_distance_against_coal_where_they_are_apart(a0, a1, ra, b0, b1, rb):
    wa, wb = np.zeros(3), np.zeros(3)
    d = capsule_distance(a0, a1, ra, b0, b1, rb, wa, wb)
    if d < 1e-3:
        return  # overlapping or touching: the brute-force test below covers them
    sa, ta = _coal_shape(a0, a1, ra)
    sb, tb = _coal_shape(b0, b1, rb)
    res = coal.DistanceResult()
    expected = coal.distance(sa, ta, sb, tb, coal.DistanceRequest(), res)
    assert d == pytest.approx(expected, abs=1e-7)
    # the witnesses: on each surface, and as far apart as the distance
    assert np.linalg.norm(wb - wa) == pytest.approx(d, abs=1e-9)
    s, t = segment_params(a0, a1, b0, b1)
    assert np.linalg.norm(wa - (a0 + s * (a1 - a0))) == pytest.approx(ra, abs=1e-9)
    assert np.linalg.norm(wb - (b0 + t * (b1 - b0))) == pytest.approx(rb, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(point, point, radius, point, point, radius)
@example(np.zeros(3), np.zeros(3), 0.0, np.array([0.0, 0.0, 1e-9]), np.zeros(3), 0.0)  # 1 nm
def test_capsule_distance_against_a_brute_force_search_overlaps_included(a0, a1, ra, b0, b1, rb):
    wa, wb = np.zeros(3), np.zeros(3)
    d = capsule_distance(a0, a1, ra, b0, b1, rb, wa, wb)
    brute = _brute_segment_distance(a0, a1, b0, b1) - ra - rb
    # the grid's points are at most half a step from the true closest ones
    step = (np.linalg.norm(a1 - a0) + np.linalg.norm(b1 - b0)) / 200.0
    assert brute - step - 1e-12 <= d <= brute + 1e-12


def test_parallel_and_point_segments():
    wa, wb = np.zeros(3), np.zeros(3)
    a0, a1 = np.array([0.0, 0, 0]), np.array([1.0, 0, 0])
    b0, b1 = np.array([0.5, 0.3, 0]), np.array([1.5, 0.3, 0])  # parallel, overlapping in x
    assert capsule_distance(a0, a1, 0.05, b0, b1, 0.05, wa, wb) == pytest.approx(0.2)
    p = np.array([2.0, 0.0, 0.0])  # a sphere beyond the end
    assert capsule_distance(a0, a1, 0.0, p, p, 0.1, wa, wb) == pytest.approx(0.9)
    assert capsule_distance(p, p, 0.1, p + [0, 0, 0.5], p + [0, 0, 0.5], 0.1, wa, wb) == (
        pytest.approx(0.3))  # fmt: skip


def test_the_standard_body_has_winters_proportions_and_scales_with_height():
    for height in (1.55, 1.75, 1.95):
        body = {c.name: c for c in standard_body(height)}
        # the upright head: its top H − 0.70 H above T8 (within 2.5 cm), the shoulders at
        # 0.118 H, 0.259 H apart, the arms' segments Winter's lengths
        head = body["head yaw +0 pitch +0"]
        assert head.a[2] + head.radius == pytest.approx(0.30 * height, abs=0.025)
        left, right = body["left upper arm"], body["right upper arm"]
        assert left.a[2] == pytest.approx(0.118 * height) and left.a[1] == -right.a[1] > 0
        assert left.a[1] - right.a[1] == pytest.approx(0.259 * height)
        assert np.linalg.norm(left.b - left.a) == pytest.approx(0.186 * height)
        assert np.linalg.norm(body["right forearm"].b - body["right forearm"].a) == (
            pytest.approx(0.146 * height))  # fmt: skip
        assert body["pelvis"].a[2] == pytest.approx(-0.17 * height)
    with pytest.raises(ConfigError, match="wearer-height"):
        standard_body(0.5)


def test_the_head_sweep_covers_its_range_about_c1():
    c1 = np.array([0.0, 0.0, 0.3])
    spheres = head_sweep(c1, 0.095, np.array([0.02, 0.0, 0.08]))
    assert len(spheres) == 15
    for s in spheres:  # every centre the offset's length from C1
        assert np.linalg.norm(s.a - c1) == pytest.approx(math.hypot(0.02, 0.08))
    nose_down = next(s for s in spheres if s.name.endswith("pitch +30") and "yaw +0" in s.name)
    assert nose_down.a[0] > 0.05  # pitched forward: the centre moves in front of C1
    turned = next(s for s in spheres if s.name.startswith("head yaw +70 pitch +0"))
    assert turned.a[1] > 0.015  # yawed left: the 2 cm forward offset points left


def test_the_body_moves_with_the_torso_frame_and_not_its_transpose():
    body = standard_body(1.75)
    rot = Rotation.from_euler("xyz", [0.2, -0.5, 0.9])
    p = np.array([0.3, -0.2, 1.2])
    moved = in_world(body, p, rot.as_matrix())
    for before, after in zip(body, moved, strict=True):
        assert np.allclose(after.a, p + rot.apply(before.a))  # SciPy's rotation, not ours
    head = next(c for c in moved if c.name == "head yaw +0 pitch +0")
    flipped = p + rot.inv().apply(body[[c.name for c in body].index(head.name)].a)
    assert not np.allclose(head.a, flipped)  # a transposed torso rotation would be caught


def test_the_arms_links_and_which_the_mount_alone_places():
    arm = ArmModel.builtin("gen3lite")
    links = arm_links(arm)
    assert links[0].name == "base→joint_1" and links[0].mount_placed
    # joint_2 sits 3 cm off joint_1's axis: its link swings less than MOUNT_SWING, the mount's
    assert links[1].name == "joint_1→joint_2" and links[1].mount_placed
    assert not any(k.mount_placed for k in links[2:])
    # the swing measured here: joint_2's origin over joint_1's range, at most 2 × 3 cm
    lo, hi = arm.limits.search_box()
    swing = [arm.joint_origins(np.r_[a, np.zeros(arm.n - 1)])[1]
             for a in np.linspace(lo[0], hi[0], 9)]  # fmt: skip
    assert np.max(np.linalg.norm(np.array(swing) - swing[0], axis=1)) < MOUNT_SWING
    q = np.zeros(arm.n)
    pts = arm_points(arm, q)
    assert np.allclose(pts[-1], arm.fk(q)[0]) and np.allclose(pts[1:-1], arm.joint_origins(q))
    rows = np.random.default_rng(2).uniform(lo, hi, size=(4, arm.n))  # many rows at once
    assert np.allclose(arm.points_of(rows), [arm_points(arm, r) for r in rows], atol=1e-12)


def test_clearances_name_the_closest_pair_per_part():
    arm = ArmModel.builtin("gen3lite")
    mount = Mount.preset("right")
    q = np.zeros(arm.n)
    links = arm_links(arm)
    caps = link_capsules(arm, mount, q, links, radius=0.04)
    # a sphere 10 cm beyond the EE link's end, along the link: 10 cm − its radius − 4 cm
    end = caps[-1]
    away = end.b + 0.10 * (end.b - end.a) / np.linalg.norm(end.b - end.a)
    body = [Capsule("probe", "probe", away, away, 0.02)]
    found = clearances(caps, links, body)
    assert found[("probe", False)].distance == pytest.approx(0.10 - 0.02 - 0.04, abs=1e-9)
    assert found[("probe", False)].link == links[-1].name


def test_a_runs_clearance_is_the_smallest_over_its_rows_with_the_time_it_was_near():
    """A probe sphere 10 cm beyond the EE link's end: with the joints still for 2 s the run's
    clearance is 0.10 − 0.02 − 0.04 m (closed form) on the EE link, near (< 5 cm) the whole
    span; and over random rows, per body part, the smallest of the pairwise table's."""
    arm, mount = ArmModel.builtin("gen3lite"), Mount.preset("right")
    links = arm_links(arm)
    q = np.zeros(arm.n)
    end = link_capsules(arm, mount, q, links, radius=0.04)[-1]
    away = end.b + 0.10 * (end.b - end.a) / np.linalg.norm(end.b - end.a)
    probe = [Capsule("probe", "probe", away, away, 0.02)]
    t = np.linspace(0.0, 2.0, 121)
    (got,) = [c for c in run_clearance(arm, mount, t, np.tile(q, (t.size, 1)), probe, links)
              if not c.mount_placed]  # fmt: skip
    assert got.distance == pytest.approx(0.04, abs=1e-9) and got.link == links[-1].name
    assert got.near_s == pytest.approx(2.0)
    rng = np.random.default_rng(5)
    lo, hi = arm.limits.search_box()
    rows = rng.uniform(lo, hi, size=(12, arm.n))
    body = standard_body(arm_side="right", mount_p_hb=mount.p_hb)
    summary = run_clearance(arm, mount, np.arange(12) / 60.0, rows, body, links)
    for c in summary:
        per_row = [clearances(link_capsules(arm, mount, r, links), links, body)[(c.part,
                   c.mount_placed)].distance for r in rows]  # fmt: skip
        assert c.distance == pytest.approx(min(per_row), abs=1e-12), c.part
        assert c.at == pytest.approx(int(np.argmin(per_row)) / 60.0)


def test_a_link_whose_start_the_mount_places_begins_one_radius_along_it():
    """On the Gen3 lite the upper arm (joint_2 → joint_3) starts where the mount places
    joint_2: its capsule begins 4 cm along it (the sphere about joint_2 is the mount link's
    end cap); the links further out start at their joints."""
    from sracomp.body.arm_shape import link_segment

    arm = ArmModel.builtin("gen3lite")
    links = {k.name: k for k in arm_links(arm)}
    upper = links["joint_2→joint_3"]
    assert upper.from_mount and not upper.mount_placed
    assert not links["joint_3→joint_4"].from_mount
    pts = arm_points(arm, np.zeros(arm.n))
    a, b = pts[upper.start], pts[upper.end]
    start, end = link_segment(a, b, upper, 0.04)
    assert np.linalg.norm(start - a) == pytest.approx(0.04) and np.array_equal(end, b)
    assert np.allclose(np.cross(start - a, b - a), 0.0, atol=1e-12)


def test_the_compare_table_shows_each_runs_nearest_moved_link(setup):
    """compare's row carries the run's smallest clearance of the moved links and its body
    part, the clearance index's own (here the default posture's head sweep overlap)."""
    from sracomp.evaluation.compare import rows_to_markdown, run_compare
    from sracomp.sim.conditions import get_conditions

    rows, records = run_compare(setup, ["ud"], ["rjm"], [get_conditions("paper")])
    (rec,) = [r for r in records if r.method == "rjm"]
    nearest = min((c for c in rec.clearance if not c.mount_placed), key=lambda c: c.distance)
    assert rows[0].clearance == nearest.distance and rows[0].clearance_part == nearest.part
    assert f"| {1000 * nearest.distance:.0f} {nearest.part} |" in rows_to_markdown(rows)


def test_a_mount_that_puts_its_own_links_inside_the_clearance_is_said(setup):
    """The links the mount places cannot be moved by any posture: their distance from the head
    sweep and neck (the clearance table's own figure for them) is said when it is inside
    --clearance, with the controller's keep_clear turned on by the option."""
    from sracomp.app.options import RobotOptions
    from sracomp.app.setup import build_setup
    from sracomp.body.keep_clear import mount_clearance

    arm, mount = setup.arm, setup.mount
    placed, _, _ = mount_clearance(arm, mount, setup.q0)
    body = [c for c in standard_body(arm_side=mount.side, mount_p_hb=mount.p_hb)
            if c.part in ("head", "neck")]  # fmt: skip
    links = arm_links(arm)
    table = clearances(link_capsules(arm, mount, setup.q0, links), links, body)
    assert placed == pytest.approx(min(c.distance for (_, kind), c in table.items() if kind))
    said: list[str] = []
    built = build_setup(RobotOptions(clearance="0.08"), say=said.append, warm=False)
    assert built.controller.keep_clear
    assert any("the mount itself puts link" in s and "inside --clearance 0.08" in s
               for s in said), said  # fmt: skip
    quiet: list[str] = []  # the default keeps clear; the shipped preset's mount is documented
    assert build_setup(RobotOptions(), say=quiet.append, warm=False).controller.keep_clear
    assert not any("the mount itself" in s for s in quiet), quiet
    off = build_setup(RobotOptions(clearance="0"), say=quiet.append, warm=False)
    assert not off.controller.keep_clear
    shifted: list[str] = []  # a mount of the user's own is said with the default too
    build_setup(RobotOptions(mount_offset="0,0.02,0"), say=shifted.append, warm=False)
    assert any("the mount itself puts link" in s for s in shifted), shifted


def _segments_at_rest(height: float = 1.75) -> np.ndarray:
    """BODY_SEGMENTS' origins in Σ_H for the standard body (C7, C1, both shoulders, elbows,
    wrists): what a suit measures of a wearer standing as the standard body does."""
    from sracomp.body.model import (
        C1_HEIGHT,
        C7_HEIGHT,
        FOREARM,
        SHOULDER_HEIGHT,
        SHOULDER_WIDTH,
        T8_HEIGHT,
        UPPER_ARM,
    )  # fmt: skip

    def z(f: float) -> float:
        return (f - T8_HEIGHT) * height

    out = [[0.0, 0.0, z(C7_HEIGHT)], [0.0, 0.0, z(C1_HEIGHT)]]
    for sign in (-1.0, 1.0):  # right first (BODY_SEGMENTS' order)
        shoulder = np.array([0.0, sign * SHOULDER_WIDTH * height / 2.0, z(SHOULDER_HEIGHT)])
        elbow = shoulder - [0.0, 0.0, UPPER_ARM * height]
        out += [shoulder, elbow, elbow - [0.0, 0.0, FOREARM * height]]
    return np.array(out)


def test_measured_parts_are_the_standard_bodys_when_the_wearer_stands_as_it_does():
    """Segments placed as the standard body's joints, the torso yawed 40° and moved: the
    measured head sphere, neck and arms in Σ_H are the standard body's own capsules (the head:
    its sweep's centre sphere); a head pitched 30° turns the head's offset with it. A torso
    rotation applied the wrong way round moves every part."""
    from scipy.spatial.transform import Rotation

    from sracomp.body.measured import MEASURED_PARTS, measured_capsules
    from sracomp.spatial import matrix_to_quat

    r = Rotation.from_euler("z", 40.0, degrees=True).as_matrix()
    p = np.array([0.3, -0.2, 1.2])
    local = _segments_at_rest()
    caps = measured_capsules(p, matrix_to_quat(r), p + local @ r.T)
    std = {c.name: c for c in standard_body()}
    expect = {"measured head": std["head yaw +0 pitch +0"], "measured neck": std["neck"]}
    for side in ("right", "left"):
        for part in ("upper arm", "forearm", "hand"):
            expect[f"measured {side} {part}"] = std[f"{side} {part}"]
    for row, (name, _, _) in zip(caps, MEASURED_PARTS, strict=True):
        want = expect[name]
        assert np.allclose(row[:3], want.a, atol=1e-12), name
        assert np.allclose(row[3:6], want.b, atol=1e-12), name
        assert row[6] == pytest.approx(want.radius), name
    pitched = Rotation.from_euler("y", 30.0, degrees=True).as_matrix()
    head = measured_capsules(p, matrix_to_quat(r), p + local @ r.T, matrix_to_quat(r @ pitched))[0]
    sweep = std["head yaw +0 pitch +30"]
    assert np.allclose(head[:3], sweep.a, atol=1e-12)
    wrong = measured_capsules(p, matrix_to_quat(r.T), p + local @ r.T)
    assert not np.allclose(wrong[2, :6], caps[2, :6], atol=1e-3)


def test_a_part_whose_segments_are_missing_stays_the_standard_bodys():
    from sracomp.body.measured import measured_capsules
    from sracomp.motion.trajectory import BODY_SEGMENTS

    segments = _segments_at_rest()
    segments[BODY_SEGMENTS.index("RightHand")] = np.nan  # no right wrist: forearm and hand
    caps = measured_capsules(np.zeros(3), np.array([1.0, 0, 0, 0]), segments)
    assert np.isnan(caps[3:5]).all() and np.isfinite(caps[[0, 1, 2, 5, 6, 7]]).all()


@pytest.mark.skipif(not (SHARED / "fixtures" / "real").is_dir(),
                    reason="../shared/fixtures/real is not beside the checkout")  # fmt: skip
def test_the_real_takes_carry_the_wearers_segments_and_the_sensor_passes_them_on():
    """The dancer's segment-positions CSV and the MVN v4 MVNX carry every segment of
    BODY_SEGMENTS (the MVNX also the head's orientation); their samples pass them on with the
    torso's position error (its drift moves the whole body), so the parts in Σ_H are the
    true ones."""
    from sracomp.body.measured import measured_capsules
    from sracomp.io.recordings import load_recording
    from sracomp.motion.sensor import SensorModel

    real = SHARED / "fixtures" / "real"
    dancer, _ = load_recording(str(real / "dancer_xsens_positions.csv"), "T8", {})
    mvnx, _ = load_recording(str(real / "upper_body_mvn2019.mvnx"), "T8", {})
    assert dancer.segments.shape == (len(dancer.t), 8, 3) and dancer.head_q is None
    assert np.isfinite(mvnx.segments).all() and mvnx.head_q.shape == (len(mvnx.t), 4)
    sensor = SensorModel(rate=60.0, latency=0.0, noise_pos=0.0, noise_rot=0.0, drift=0.01,
                         seed=3)  # fmt: skip
    samples = sensor.measure(mvnx, np.arange(0.0, 1.0, 1 / 60.0))
    late = samples[-1]
    truth = mvnx.sample(late.t)
    assert not np.allclose(late.p, truth.p, atol=1e-6)  # the drift moved the torso
    assert np.allclose(measured_capsules(late.p, late.q, late.segments, late.head_q),
                       measured_capsules(truth.p, truth.q, truth.segments, truth.head_q),
                       atol=1e-9)  # fmt: skip

"""Working posture and bringing your own arm: gradients against finite differences, the
compensation-aware choice, the cache, the posture command, and URDFs written here (a UR3 from its
published DH table, a Z1-like arm whose gripper joint and a link share a name)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from sracomp.cli.main import main
from sracomp.errors import RobotModelError
from sracomp.io.posture_cache import SHIPPED, posture_key, working_posture
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.dh import UR3_DH, urdf_from_dh
from sracomp.kinematics.example_arms import EXAMPLE_ROBOT_DATA_ARMS, robots_dir
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.posture import (
    POOR_SIGMA,
    _Problem,
    default_target,
    find_posture,
    posture_report,
    torso_contains,
)


@pytest.fixture
def ur3(tmp_path) -> Path:
    path = tmp_path / "ur3.urdf"
    path.write_text(urdf_from_dh("ur3", UR3_DH))
    return path


@pytest.fixture
def z1_like(tmp_path) -> Path:
    """A 6-DoF arm ending in a gripper: a fixed joint *and* a link called gripperStator, then a
    revolute jointGripper moving gripperMover (the shape of Unitree Z1's description)."""
    text = urdf_from_dh("z1like", UR3_DH).replace("</robot>\n", "")
    text += (
        '  <link name="gripperStator"/>\n  <link name="gripperMover"/>\n'
        '  <joint name="gripperStator" type="fixed"><parent link="tool0"/>'
        '<child link="gripperStator"/><origin xyz="0 0 0.05"/></joint>\n'
        '  <joint name="jointGripper" type="revolute"><parent link="gripperStator"/>'
        '<child link="gripperMover"/><origin xyz="0.03 0 0"/><axis xyz="0 1 0"/>'
        '<limit lower="-1.5" upper="0" velocity="1" effort="10"/></joint>\n</robot>\n'
    )
    path = tmp_path / "z1like.urdf"
    path.write_text(text)
    return path


def test_dh_urdf_matches_the_dh_product(ur3):
    """FK of the URDF written from the DH table equals the product of DH transforms."""
    arm = ArmModel(ur3)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(-3, 3, 6)
        t = np.eye(4)
        for row, th in zip(UR3_DH, q, strict=True):
            c, s, ca, sa = np.cos(th), np.sin(th), np.cos(row.alpha), np.sin(row.alpha)
            t = t @ np.array(
                [[c, -s * ca, s * sa, row.a * c], [s, c * ca, -c * sa, row.a * s],
                 [0, sa, ca, row.d], [0, 0, 0, 1]]
            )  # fmt: skip
        p, r = arm.fk(q)
        assert np.allclose(p, t[:3, 3], atol=1e-9) and np.allclose(r, t[:3, :3], atol=1e-9)


def test_cost_gradient_matches_finite_differences(gen3lite, right_mount):
    prob = _Problem(gen3lite, right_mount, default_target(right_mount), margin=0.6)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(prob.lo, prob.hi)
        _, grad = prob.cost_and_grad(q)
        fd = np.zeros_like(q)
        for k in range(len(q)):
            dq = np.zeros_like(q)
            dq[k] = 1e-6
            fd[k] = (prob.cost_and_grad(q + dq)[0] - prob.cost_and_grad(q - dq)[0]) / 2e-6
        assert np.allclose(grad, fd, atol=1e-5)
        assert np.allclose(prob.reach_jacobian(q), gen3lite.jacobian(q)[:3])


def test_worst_case_choice_is_never_worse_than_the_nominal(ur3, panda):
    for arm, side in ((ArmModel(ur3), "right"), (panda, "left")):
        mount = Mount.preset(side)
        target = default_target(mount)  # given: the comparison is at one target
        nominal = find_posture(arm, mount, target, criterion="nominal")
        chosen = find_posture(arm, mount, target)
        assert chosen.worst_sigma_position >= nominal.worst_sigma_position - 1e-9
        p, _ = arm.fk(chosen.q)
        target_b = mount.r_hb.T @ (default_target(mount) - mount.p_hb)
        assert np.allclose(p, target_b, atol=1e-6)


def test_report_worst_case_against_a_displaced_target(gen3lite, right_mount):
    """The excursion's postures really hold the EE: σ at the displaced target, recomputed."""
    q0 = working_posture(gen3lite, right_mount).q
    rep = posture_report(gen3lite, right_mount, q0, excursion=0.10)
    assert rep.worst_sigma_position <= rep.sigma_position
    assert 0.05 < rep.worst_sigma_position < rep.sigma_position
    small = posture_report(gen3lite, right_mount, q0, excursion=0.0)
    assert small.worst_sigma_position == pytest.approx(small.sigma_position, rel=1e-4)


def test_ur3_default_target_warns_and_a_closer_target_is_better(ur3, tmp_path, capsys):
    arm = ArmModel(ur3)
    mount = Mount.preset("right")
    far = find_posture(arm, mount, default_target(mount))  # asked for: kept, with a warning
    assert far.poorly_conditioned and far.worst_sigma_position < POOR_SIGMA
    assert "poorly conditioned" in far.warning() and "--target" in far.warning()
    assert far.note == ""
    near = find_posture(arm, mount, np.array([0.30, -0.09, 0.10]))
    assert near.worst_sigma_position > 2 * far.worst_sigma_position
    # no target given: the default is poor, so the target is searched and the choice said
    chosen = find_posture(arm, mount)
    assert not chosen.poorly_conditioned
    assert chosen.worst_sigma_position > 2 * far.worst_sigma_position
    assert "poorly conditioned" in chosen.note and "chose target" in chosen.note
    assert not torso_contains(chosen.target_h)
    p, _ = arm.fk(chosen.q)  # the posture really puts the EE on the chosen target
    assert np.allclose(mount.p_hb + mount.r_hb @ p, chosen.target_h, atol=1e-6)
    assert main(["posture", "--robot", str(ur3), "--clearance", "0"]) == 0  # the plain search
    err = capsys.readouterr().err
    assert "note: the default target" in err and "poorly conditioned" not in err.split("note")[0]
    assert main(["posture", "--robot", str(ur3), "--target", "0.30,-0.09,0.10",
                 "--clearance", "0"]) == 0
    out = capsys.readouterr()
    assert "poorly conditioned" not in out.err and "σ_min(J_Mv)" in out.out


def test_cache_is_used_and_shipped_postures_are_current(gen3lite, tmp_path, monkeypatch, ur3):
    monkeypatch.setenv("SRACOMP_CACHE", str(tmp_path / "cache"))
    said: list[str] = []
    arm = ArmModel(ur3)
    first = working_posture(arm, Mount.preset("right"), progress=said.append)
    assert len(said) == 1 and "searching the working posture" in said[0]
    again = working_posture(arm, Mount.preset("right"), progress=said.append)
    assert len(said) == 1 and np.array_equal(first.q, again.q)  # from the cache
    other = working_posture(arm, Mount.preset("right"), np.array([0.3, -0.09, 0.1]),
                            progress=said.append)  # fmt: skip
    assert len(said) == 2 and not np.allclose(other.q, first.q)  # another key
    (tmp_path / "cache" / "postures").chmod(0o500)  # a cache that cannot be written: no error
    try:
        working_posture(arm, Mount.preset("left"), progress=said.append)
    finally:
        (tmp_path / "cache" / "postures").chmod(0o700)
    # the built-in arms' shipped postures are what the search finds today
    shipped = json.loads(SHIPPED.read_text())
    for mount_side in ("right", "left"):
        mount = Mount.preset(mount_side)
        params = {"starts": 6, "seed": 0, "margin": 0.6, "excursion": 0.10}
        key = posture_key(gen3lite, mount, default_target(mount), {**params, "target_search": 1})
        assert key in shipped
        fresh = find_posture(gen3lite, mount, **params)
        assert np.allclose(shipped[key]["q0"], fresh.q, atol=1e-6)
    # ... and the --clearance 0.08 one (right shoulder: the search costs ~4 s)
    from sracomp.body.keep_clear import KeepClear

    mount = Mount.preset("right")
    keep = KeepClear.standard(gen3lite, mount, 0.08)
    params = {"starts": 6, "seed": 0, "margin": 0.6, "excursion": 0.10}
    key = posture_key(gen3lite, mount, default_target(mount),
                      {**params, "clearance": 0.08, "wearer_height": 1.75, "links": 3,
                       "target_search": 1})  # fmt: skip
    assert key in shipped
    fresh = find_posture(gen3lite, mount, keep=keep, **params)
    assert np.allclose(shipped[key]["q0"], fresh.q, atol=1e-6)


def test_gripper_joint_is_locked_and_ambiguous_names_are_one_line(z1_like, capsys):
    arm = ArmModel(z1_like)
    assert arm.n == 6 and "jointGripper" not in arm.joint_names
    assert arm.ee_frame == "gripperStator"
    assert any("jointGripper locked" in note for note in arm.notes)
    with pytest.raises(RobotModelError, match=re.escape(
        "EE frame 'gripperStator' is ambiguous in z1like.urdf: several frames have that name "
        "(joint:gripperStator, link:gripperStator)"
    )):  # fmt: skip
        ArmModel(z1_like, ee_frame="gripperStator")
    assert ArmModel(z1_like, ee_frame="link:gripperStator").n == 6
    with_gripper = ArmModel(z1_like, ee_frame="gripperMover")
    assert with_gripper.n == 7 and with_gripper.joint_names[-1] == "jointGripper"
    code = main(["posture", "--robot", str(z1_like), "--ee-frame", "gripperStator"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "ambiguous" in err
    main(["posture", "--robot", str(z1_like), "--target", "0.3,-0.2,0.25"])
    err = capsys.readouterr().err
    assert "note: z1like.urdf: gripper joint jointGripper locked" in err  # said at load


def test_negative_list_values_are_accepted(capsys):
    q0 = "-0.5938,-1.8659,0.7541,0.0619,-0.8996,0.0"
    assert main(["posture", "--mount", "left", "--q0", q0, "--mount-offset", "-0.02,0,0"]) == 0
    out = capsys.readouterr().out
    assert "-0.5938" in out


def test_unreachable_target_says_what_to_do(capsys):
    code = main(["posture", "--target", "1.5,0,0"])
    errors = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("sracomp:")]
    assert code == 2 and len(errors) == 1
    assert "which reaches" in errors[0] and "--target" in errors[0]


def test_posture_figure(tmp_path, capsys):
    out = tmp_path / "posture.png"
    assert main(["posture", "--robot", "panda", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"


def test_posture_prints_the_clearance_of_every_body_part(capsys):
    """The default posture's clearance from the standard body, links the joints move and the
    links the mount alone places apart; the head over its sweep; a taller wearer's head is
    higher, so nearer the arm's upper links."""
    import re

    def head_mm(height: str) -> float:
        assert main(["posture", "--wearer-height", height]) == 0
        out = capsys.readouterr().out
        assert "clearance from the wearer" in out and "head yaw" in out
        for part in ("trunk", "neck", "arms", "pelvis"):
            assert re.search(rf"│ {part}\s+│ joints", out), part
        return float(re.search(r"│ head\s+│ joints\s+│\s+(-?\d+)", out).group(1))

    assert head_mm("1.95") < head_mm("1.55")
    assert main(["posture", "--wearer-height", "0.3"]) == 2
    assert "wearer-height" in capsys.readouterr().err


def test_info_shows_every_key_whole(capsys):
    from sracomp.app.loop import LiveConfig
    from sracomp.compensation.controller import ControllerConfig
    from sracomp.config import describe
    from sracomp.sim.conditions import Conditions

    assert main(["info"]) == 0
    out = capsys.readouterr().out
    for cls in (ControllerConfig, Conditions, LiveConfig):
        for key, default, _, _ in describe(cls):
            assert re.search(rf"│ {re.escape(key)} +│ {re.escape(default)} ", out), key
    assert "0.0166667" in out and "0.016666666" not in out
    assert "[controller] table" in out and "[conditions] table" in out
    # the mount presets' numbers, as a lab building the bracket needs them
    from sracomp.kinematics.mount import SHOULDER_PRESETS

    for side, p in SHOULDER_PRESETS.items():
        shown = "[" + ", ".join(f"{x:g}" for x in p) + "]"
        assert re.search(rf"│ {side} +│ {re.escape(shown)} +│ 1 0 0; 0 1 0; 0 0 1 ", out), side


def _yaw_arm(tmp_path: Path, lower: float, upper: float, first: str = "revolute",
             link: float = 0.3, pitch: float = 1.2) -> ArmModel:  # fmt: skip
    """A 3-joint arm: a yaw joint about the base's z (limits ``lower``..``upper``), then two
    pitch joints (the first within ±``pitch``, 1.2 rad) with ``link`` m links (0.3). The yaw
    that puts the EE on a target (x, y) off the z axis is atan2(y, x) — or that ± π with the
    arm folded back over the top, which the pitch limits forbid — so the yaw a posture needs
    is known in closed form."""
    limit = "" if first == "continuous" else f'<limit lower="{lower}" upper="{upper}" '
    limit += "" if first == "continuous" else 'velocity="1" effort="1"/>'
    if first == "continuous":
        limit = '<limit velocity="1" effort="1"/>'
    text = f"""<robot name="yaw3">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tip"/>
  <joint name="yaw" type="{first}"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>{limit}</joint>
  <joint name="pitch1" type="revolute"><parent link="l1"/><child link="l2"/>
    <axis xyz="0 1 0"/><limit lower="{-pitch}" upper="{pitch}" velocity="1" effort="1"/></joint>
  <joint name="pitch2" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 {link}"/><axis xyz="0 1 0"/>
    <limit lower="0.2" upper="2.6" velocity="1" effort="1"/></joint>
  <joint name="flange" type="fixed"><parent link="l3"/><child link="tip"/>
    <origin xyz="0 0 {link}"/></joint>
</robot>
"""
    path = tmp_path / f"yaw3_{lower}_{upper}_{first}_{link}_{pitch}.urdf"
    path.write_text(text)
    return ArmModel(path, "base", "tip")


def _target_h(mount: Mount, yaw: float) -> np.ndarray:
    """A target in Σ_H 0.35 m from the yaw axis at angle ``yaw`` in Σ_B, 0.2 m up."""
    target_b = np.array([0.35 * np.cos(yaw), 0.35 * np.sin(yaw), 0.2])
    return mount.p_hb + mount.r_hb @ target_b


def test_search_box_is_the_joints_real_range(tmp_path):
    """Continuous: one turn ±π; a finite range beyond ±π (a Jaco's [0.82, 5.46]) as it is;
    capped at ±2π."""
    cont = _yaw_arm(tmp_path, 0, 0, first="continuous")
    assert np.isinf(cont.limits.lower[0])
    lo, hi = cont.limits.search_box()
    assert lo[0] == pytest.approx(-np.pi) and hi[0] == pytest.approx(np.pi)
    lo, hi = _yaw_arm(tmp_path, 0.82, 5.46).limits.search_box()
    assert (lo[0], hi[0]) == pytest.approx((0.82, 5.46))
    assert (lo[2], hi[2]) == pytest.approx((0.2, 2.6))
    lo, hi = _yaw_arm(tmp_path, -9.0, 9.0).limits.search_box()
    assert (lo[0], hi[0]) == pytest.approx((-2 * np.pi, 2 * np.pi))


def test_a_posture_beyond_pi_is_found(tmp_path):
    """The needed yaw is 4.0 rad (the target's direction −2.28 rad + 2π), inside the joint's
    [0.5, 5.5]: a box clipped to ±π could never hold it."""
    arm, mount = _yaw_arm(tmp_path, 0.5, 5.5), Mount.preset("right")
    rep = find_posture(arm, mount, _target_h(mount, 4.0))
    assert rep.q[0] == pytest.approx(4.0, abs=1e-6)
    assert rep.margin_used == 0.6 and rep.note == ""


@pytest.mark.parametrize(("upper", "kept"), [(0.2, 0.15), (0.31, 0.3), (0.1, 0.0)])
def test_the_margin_falls_back_and_says_so(tmp_path, upper, kept):
    """The target needs yaw = 0, ``upper`` from the joint's upper limit (a margin is at most a
    tenth of the range, here (3 + upper) / 10 = 0.31–0.33 rad): 0.6 rad cannot be kept, the
    largest of 0.3, 0.15, 0 that fits is, and the note says so."""
    arm, mount = _yaw_arm(tmp_path, -3.0, upper), Mount.preset("right")
    rep = find_posture(arm, mount, _target_h(mount, 0.0))
    assert rep.q[0] == pytest.approx(0.0, abs=1e-6)
    assert rep.margin_used == kept
    assert f"kept {kept:g} rad" in rep.note and "0.6 rad" in rep.note
    asked = find_posture(arm, mount, _target_h(mount, 0.0), margin=kept)
    assert asked.margin_used == kept and asked.note == ""


def test_a_search_ends_within_its_budget(tmp_path, monkeypatch):
    """A target no posture reaches within the limits (it needs yaw 0, the joint allows
    1–2 rad): the search stops after max_solves local solves and says so; a time cap of 0
    solves nothing."""
    arm, mount = _yaw_arm(tmp_path, 1.0, 2.0), Mount.preset("right")
    calls = []
    original = _Problem.solve
    monkeypatch.setattr(_Problem, "solve", lambda self, q: calls.append(1) or original(self, q))
    with pytest.raises(RobotModelError, match="after 5 local solves"):
        find_posture(arm, mount, _target_h(mount, 0.0), max_solves=5)
    assert len(calls) == 5
    calls.clear()
    with pytest.raises(RobotModelError, match="within its joint limits"):
        find_posture(arm, mount, _target_h(mount, 1.5), time_cap=0.0)
    assert calls == []


@pytest.mark.parametrize("name", sorted(EXAMPLE_ROBOT_DATA_ARMS))
def test_every_example_robot_data_arm_gets_a_good_default_posture(name, tmp_path, monkeypatch):
    """The arms of example-robot-data (a test extra) with their own frames, on the right
    shoulder, no target given, an empty posture cache: a posture is found, well conditioned
    over the excursion, its EE on its target (forward kinematics, in Σ_H) outside the trunk,
    its joints within their limits by the margin it reports (per joint at most a tenth of its
    search range)."""
    robots = robots_dir()
    assert robots is not None, "example-robot-data is a test extra: pip install -e '.[test]'"
    monkeypatch.setenv("SRACOMP_CACHE", str(tmp_path))
    path, base, ee = EXAMPLE_ROBOT_DATA_ARMS[name]
    arm = ArmModel.load(str(robots / path), base, ee)
    mount = Mount.preset("right")
    rep = working_posture(arm, mount)
    assert not rep.poorly_conditioned, rep
    p, _ = arm.fk(rep.q)
    assert np.allclose(mount.p_hb + mount.r_hb @ p, rep.target_h, atol=1e-6)
    assert not torso_contains(rep.target_h)
    lo, hi = arm.limits.search_box()
    m = np.minimum(rep.margin_used, 0.1 * (hi - lo))
    assert np.all(rep.q >= lo + m - 1e-7) and np.all(rep.q <= hi - m + 1e-7)
    assert arm.limits.within(rep.q)


def test_a_default_target_reached_only_at_a_joint_limit_is_moved(tmp_path):
    """The yaw joint's upper limit 0.05 rad past the yaw the default target needs: there no
    margin can be kept (the issue's FR3: "kept 0 rad", 5.5 mm on random3d); the default
    search moves the target to one the joints reach off their limits (by score alone it chose
    one 0.009 rad from the yaw limit), and says so. The margin is checked here from the
    URDF's limits and the posture's joints."""
    mount = Mount.preset("right")
    b = mount.r_hb.T @ (default_target(mount) - mount.p_hb)
    yaw = float(np.arctan2(b[1], b[0]))
    arm = _yaw_arm(tmp_path, yaw - 2.5, yaw + 0.05, link=0.4, pitch=2.0)
    assert find_posture(arm, mount, default_target(mount)).margin_used == 0.0
    rep = find_posture(arm, mount)
    assert rep.margin_used > 0.0
    assert f"joints {rep.margin_used:g} rad from their limits" in rep.note
    assert np.linalg.norm(rep.target_h - default_target(mount)) > 0.01
    lim = arm.limits  # each joint's margin: the one asked, at most a tenth of its range
    asked = np.minimum(rep.margin_used, 0.1 * (lim.upper - lim.lower))
    assert np.all(np.minimum(rep.q - lim.lower, lim.upper - rep.q) >= asked - 1e-9)


def test_the_turned_torsos_postures_hold_the_ees_pose_in_the_world(gen3lite, right_mount):
    """Independent frames: with the torso turned by R_d (through T8, the world = the home
    Σ_H), each posture of the rotation excursion puts the EE — through the mount and R_d — at
    the world pose it had at q0, position and orientation; R_dᵀ for R_d would not."""
    from sracomp.kinematics.posture import _turned_postures
    from sracomp.spatial import quat_from_rotvec, quat_to_matrix

    q0 = working_posture(gen3lite, right_mount).q
    m = right_mount
    p0, r0 = gen3lite.fk(q0)
    world_p, world_r = m.p_hb + m.r_hb @ p0, m.r_hb @ r0
    prob = _Problem(gen3lite, m, default_target(m), 0.0)
    turned = _turned_postures(prob, q0, np.radians(10.0))
    assert len(turned) == 6
    for k, qd in enumerate(turned):
        turn = np.zeros(3)
        turn[k // 2] = (-1.0, 1.0)[k % 2] * np.radians(10.0)
        r_d = quat_to_matrix(quat_from_rotvec(turn))
        p, r = gen3lite.fk(qd)
        assert np.linalg.norm(r_d @ (m.p_hb + m.r_hb @ p) - world_p) < 1e-6
        assert np.allclose(r_d @ m.r_hb @ r, world_r, atol=1e-6)
        assert np.linalg.norm(r_d.T @ (m.p_hb + m.r_hb @ p) - world_p) > 1e-3  # the sign shows


def test_a_rotation_excursion_finds_a_posture_that_keeps_the_orientation(gen3lite, right_mount,
                                                                          tmp_path, monkeypatch):
    """Today's Gen3 lite posture is orientation-poor when the torso turns (σ_min of the whole
    Jacobian over ±15°, 0.03 m/rad): random6d loses the EE's orientation with every method.
    The search with the rotation excursion scores that σ and finds a posture where it is
    several times larger, and ``ours`` then keeps random6d's orientation (datasheet)."""
    from sracomp.app.setup import Setup
    from sracomp.evaluation.experiments import run_experiment
    from sracomp.motion.presets import make_trajectory
    from sracomp.sim.conditions import get_conditions

    monkeypatch.setenv("SRACOMP_CACHE", str(tmp_path))
    turn = np.radians(15.0)
    today = working_posture(gen3lite, right_mount)
    turned = working_posture(gen3lite, right_mount, rotation=turn)
    assert turned.rotation == turn and turned.worst_sigma_full > 0.0
    before = posture_report(gen3lite, right_mount, today.q, rotation=turn).worst_sigma_full
    assert turned.worst_sigma_full > 2.0 * before
    runs = [run_experiment(Setup.create(gen3lite, right_mount, q), "ours",
                           make_trajectory("random6d"), get_conditions("datasheet")).run
            for q in (today.q, turned.q)]  # fmt: skip
    assert runs[1].rms_rot_deg < 0.25 * runs[0].rms_rot_deg
    assert runs[1].rms_pos < 1.1 * runs[0].rms_pos


def test_an_arm_whose_base_link_sits_on_the_support_is_refused_naming_that_link(tmp_path,
                                                                                  monkeypatch):
    """UR5 (example-robot-data) on the right shoulder: its first moved link swings about the
    base within 2 cm of the shoulder support at any posture; the refusal names that link and
    the support, and does not send the user to move the mount (the support follows it)."""
    robots = robots_dir()
    assert robots is not None, "example-robot-data is a test extra: pip install -e '.[test]'"
    monkeypatch.setenv("SRACOMP_CACHE", str(tmp_path))
    path, base, ee = EXAMPLE_ROBOT_DATA_ARMS["ur5"]
    arm = ArmModel.load(str(robots / path), base, ee)
    mount = Mount.preset("right")
    with pytest.raises(RobotModelError) as err:
        working_posture(arm, mount, clearance=0.08)
    text = str(err.value)
    assert "shoulder_pan_joint→shoulder_lift_joint is" in text and "shoulder support" in text
    assert "move the mount" not in text and "--clearance" in text

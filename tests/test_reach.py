"""Reach: the arm's workspace shell against a closed form, the EE target in Σ_B against
invariance, and the warning + metrics for a motion that leaves the arm's reach."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sracomp.cli.main import main
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.reach import ReachShell, ee_targets_in_base
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.spatial import matrix_to_quat, quat_multiply, rpy_to_matrix

A, B, H = 0.30, 0.20, 0.10


def three_link_urdf(tmp_path: Path) -> Path:
    """Yaw at the base, a shoulder pitch H above it (on the yaw axis), links A and B."""

    def link(name: str) -> str:
        return (
            f'<link name="{name}"><inertial><mass value="0.5"/><origin xyz="0 0 0"/>'
            '<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        )

    def joint(name: str, parent: str, child: str, xyz: str, axis: str) -> str:
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>'
            f'<limit lower="-3.14159" upper="3.14159" velocity="1" effort="10"/></joint>'
        )

    text = (
        '<robot name="three">'
        + "".join(link(n) for n in ("base", "l1", "l2", "l3", "ee"))
        + joint("j1", "base", "l1", "0 0 0", "0 0 1")
        + joint("j2", "l1", "l2", f"0 0 {H}", "0 1 0")
        + joint("j3", "l2", "l3", f"{A} 0 0", "0 1 0")
        + f'<joint name="fix" type="fixed"><parent link="l3"/><child link="ee"/>'
        f'<origin xyz="{B} 0 0"/></joint></robot>'
    )
    path = tmp_path / "three.urdf"
    path.write_text(text)
    return path


def test_shell_matches_the_closed_form(tmp_path):
    arm = ArmModel(three_link_urdf(tmp_path))
    shell = ReachShell.of(arm, np.zeros(3), samples=4000)
    assert shell.centre == pytest.approx([0.0, 0.0, H])  # the shoulder
    assert shell.r_max == pytest.approx(A + B, abs=1e-4)
    assert shell.r_min == pytest.approx(A - B, abs=2e-3)
    pts = np.array([[0.0, 0.0, H + 0.4], [0.0, 0.0, H + 0.6], [0.05, 0.0, H]])
    assert shell.margin(pts) == pytest.approx([0.1, -0.1, -0.05], abs=2e-3)


def test_targets_are_invariant_under_a_common_rigid_motion(rng):
    mount = Mount.preset("right")
    n = 20
    p = rng.normal(scale=0.3, size=(n, 3))
    q = np.array([matrix_to_quat(rpy_to_matrix(*rng.uniform(-1, 1, 3))) for _ in range(n)])
    ee = np.array([0.4, -0.3, 1.1])
    before = ee_targets_in_base(mount, p, q, ee)
    r = rpy_to_matrix(0.3, -0.7, 1.9)
    d = np.array([1.0, -2.0, 0.5])
    q_moved = quat_multiply(matrix_to_quat(r), q.T).T
    after = ee_targets_in_base(mount, p @ r.T + d, q_moved, r @ ee + d)
    assert np.allclose(before, after, atol=1e-12)
    # and a torso moved by d alone asks the EE to move by -d in Σ_B (for the unrotated torso)
    ident = np.tile([1.0, 0, 0, 0], (1, 1))
    base = ee_targets_in_base(mount, np.zeros((1, 3)), ident, ee)
    moved = ee_targets_in_base(mount, d[None], ident, ee)
    assert moved[0] - base[0] == pytest.approx(mount.r_hb.T @ -d)


def walk(distance: float, duration: float = 8.0) -> TorsoTrajectory:
    """Stand 3 s, then walk ``distance`` along x at constant speed, then stand."""
    t = np.arange(0.0, duration, 0.01)
    s = np.clip((t - 3.0) / (duration - 5.0), 0.0, 1.0)
    p = np.column_stack((distance * s, 0 * t, 1.3 + 0 * t))
    return TorsoTrajectory(t, p, np.tile([1.0, 0, 0, 0], (t.size, 1)), name="walk")


def write_csv(path: Path, traj: TorsoTrajectory) -> Path:
    rows = ["t,px,py,pz,qw,qx,qy,qz"] + [
        ",".join(f"{v:.6f}" for v in (t, *p, *q))
        for t, p, q in zip(traj.t, traj.p, traj.q, strict=True)
    ]
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize(("distance", "out"), [(0.05, False), (3.0, True)])
def test_out_of_reach_is_warned_and_measured(tmp_path, capsys, distance, out):
    path = write_csv(tmp_path / "walk.csv", walk(distance))
    run = tmp_path / "r"
    code = main(
        ["simulate", "--trajectory", str(path), "--method", "rjm", "--conditions", "datasheet",
         "--out", str(run), "--no-figure"]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    reach = json.loads((run / "metrics.json").read_text())["reach"]
    if out:
        assert "warning (before the run): the motion is out of the arm's reach" in err
        assert "no controller can compensate there" in err
        # the walk leaves the ~0.76 m reach of the Gen3 lite part way: about 60 % of the run
        assert 0.3 < reach["fraction_out_of_reach"] < 0.8
        assert reach["max_torso_excursion_m"] == pytest.approx(distance, rel=1e-3)
        assert 3.0 < reach["first_out_of_reach_s"] < 5.0
    else:
        assert "out of the arm's reach" not in err
        assert reach["fraction_out_of_reach"] == 0.0 and reach["worst_workspace_margin_m"] > 0
    assert reach["arm_reach_m"] == pytest.approx(0.76, abs=0.05)  # Gen3 lite: 760 mm


def test_live_loop_says_when_the_wearer_walks_out_of_reach(setup):
    from test_live import FakeClock, make_loop, stream

    clock = FakeClock()
    events = stream(0.0, 6.0, lambda t: 0.0 if t < 2.0 else min(2.5, 1.2 * (t - 2.0)))
    loop, _ = make_loop(setup, events, clock, still_time=1.0)
    summary = loop.run(duration=6.0)
    said = [m for m in summary.messages if "beyond the arm's reach" in m]
    assert len(said) == 1  # once per homing
    assert summary.out_of_reach > 60  # the last ~1.5 s of samples at least
    assert not math.isnan(summary.rms_ee_error)


def test_a_turning_trunk_is_out_of_reach_even_where_the_position_is_not(setup):
    """The trunk bends 80° sideways (a roll about its forward axis): the EE position stays
    inside the shell throughout, but the EE orientation (held in Σ_I) is not reachable within
    the joint limits for much of it: the pose check reports it, the distance check alone does
    not. A small sway stays in reach by both."""
    from sracomp.kinematics.reach import pose_out_of_reach, reach_report

    arm, mount, q0 = setup.arm, setup.mount, setup.q0
    n = 60
    s = np.linspace(0.0, 1.0, n)
    p = np.column_stack((0 * s, 0 * s, 1.3 + 0 * s))
    q = np.array([matrix_to_quat(rpy_to_matrix(math.radians(80.0) * k, 0.0, 0.0)) for k in s])
    p_b, r_b = arm.fk(q0)
    ee_p, ee_r = mount.ee_in_world(p[0], np.eye(3), p_b, r_b)
    shell = ReachShell.of(arm, q0)
    only_shell = reach_report(shell, mount, s, p, q, ee_p, p[0])
    both = reach_report(shell, mount, s, p, q, ee_p, p[0], pose=(arm, q0, ee_r))
    pos_bad, rot_bad = pose_out_of_reach(arm, mount, q0, p, q, ee_p, ee_r)
    assert not pos_bad[0] and not rot_bad[0]  # at homing the pose is where the arm is
    assert only_shell.fraction_out == 0.0 and only_shell.warning() is None
    out = np.mean(pos_bad | rot_bad)
    assert both.fraction_out + both.fraction_orientation_out == pytest.approx(out) and out > 0.2
    assert both.warning() is not None
    sway = np.column_stack((0.02 * np.sin(6 * s), 0 * s, 1.3 + 0 * s))
    still_q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    pos_bad, rot_bad = pose_out_of_reach(arm, mount, q0, sway, still_q, ee_p, ee_r)
    assert not np.any(pos_bad | rot_bad)


def test_nearest_index_is_the_nearest_check_lower_on_ties():
    """The reach check's nearest-sample map against the full distance table's argmin (what it
    replaced: an n × m table, 160 MB for a 10-minute take)."""
    from sracomp.kinematics.reach import nearest_index

    rng = np.random.default_rng(1)
    for trial in range(200):
        n = int(rng.integers(1, 400))
        m = int(rng.integers(1, min(n, 60) + 1))
        idx = np.unique(rng.integers(0, n, m) if trial % 2 else
                        np.linspace(0, n - 1, m).round().astype(int))  # fmt: skip
        table = np.abs(np.arange(n)[:, None] - idx[None, :]).argmin(axis=1)
        assert np.array_equal(nearest_index(idx, n), table)

"""The working posture keeps clear of the wearer (issue 37): the posture search's clearance
constraint (``body.keep_clear``), checked with the clearance table computed apart."""

from __future__ import annotations

import re

import numpy as np
import pytest

from sracomp.body.arm_shape import arm_links
from sracomp.body.clearance import clearances, link_capsules
from sracomp.body.keep_clear import KEPT_CLEAR, KeepClear
from sracomp.body.model import standard_body
from sracomp.cli.main import main
from sracomp.kinematics.posture import find_posture


def moved_clearance(arm, mount, q) -> dict[str, float]:
    """Per body part, the smallest surface distance (m) of the links the joints move, from
    ``body.clearance`` (pairwise, not the constraint's code)."""
    links = arm_links(arm)
    body = standard_body(arm_side=mount.side, mount_p_hb=mount.p_hb)
    found = clearances(link_capsules(arm, mount, q, links), links, body)
    return {part: c.distance for (part, mounted), c in found.items() if not mounted}


def test_the_posture_keeps_its_links_clear_of_the_wearer(gen3lite, right_mount):
    """The default posture's moved links overlap the head's sweep; searched with an 8 cm
    clearance — more than the right-shoulder mount allows the Gen3 lite's upper arm, which
    starts at head height — the search keeps what it can over the torso excursion, says so,
    and every moved link keeps it from the head, neck, trunk and shoulder support at q0 and
    with the torso displaced ±10 cm along each axis while the EE's whole pose is held (solved
    here apart, by least squares on the EE's pose; 5 mm for the search's position-only
    excursion), still on its target and within the joint limits."""
    from scipy.optimize import least_squares

    plain = find_posture(gen3lite, right_mount)
    assert moved_clearance(gen3lite, right_mount, plain.q)["head"] < 0.0
    keep = KeepClear.standard(gen3lite, right_mount, 0.08)
    rep = find_posture(gen3lite, right_mount, keep=keep)
    kept = float(re.search(r"kept (\d\.\d+) m", rep.note).group(1))
    assert 0.04 < kept < 0.08 and "0.08 m from the wearer's head" in rep.note
    found = moved_clearance(gen3lite, right_mount, rep.q)
    for part in KEPT_CLEAR:
        assert found[part] >= kept - 1e-4, (part, found[part])
    assert rep.clearance == pytest.approx(min(found[p] for p in KEPT_CLEAR), abs=1e-9)
    p_b, rot_b = gen3lite.fk(rep.q)
    p_h = right_mount.p_hb + right_mount.r_hb @ p_b
    assert np.allclose(p_h, rep.target_h, atol=1e-5)
    assert gen3lite.limits.within(rep.q)
    lo, hi = gen3lite.limits.lower, gen3lite.limits.upper
    for axis in range(3):
        for sign in (-1.0, 1.0):
            d = np.zeros(3)
            d[axis] = sign * 0.10
            goal = right_mount.r_hb.T @ (p_h - d - right_mount.p_hb)  # the EE held in Σ_I

            def pose_error(q, goal=goal):
                p, r = gen3lite.fk(q)  # position (m) and rotation matrix
                return np.concatenate((p - goal, 0.1 * (r - rot_b).ravel()))

            q_d = least_squares(pose_error, rep.q, bounds=(lo, hi), xtol=1e-12).x
            assert np.linalg.norm(pose_error(q_d)[:3]) < 1e-4
            moved = moved_clearance(gen3lite, right_mount, q_d)
            for part in KEPT_CLEAR:
                assert moved[part] >= kept - 0.005, (axis, sign, part, moved[part])


def test_posture_clearance_option_and_its_errors(capsys):
    assert main(["posture", "--clearance", "0.04"]) == 0
    captured = capsys.readouterr()
    head = float(re.search(r"│ head\s+│ joints\s+│\s+(-?\d+)", captured.out).group(1))
    assert head >= 39.9
    assert main(["posture", "--clearance", "0.5"]) == 2
    assert "--clearance must be between 0 and 0.3 m" in capsys.readouterr().err


def test_the_default_arm_keeps_clear_of_the_wearer_and_0_turns_it_off(tmp_path, capsys):
    """Without --clearance a run keeps every link the joints move ≥ 5 cm from the standard
    wearer's head sweep and ≥ 3 cm from the trunk (the issue's targets), with the dampers on;
    --clearance 0 is the arm without it, whose upper arm passes within 5 cm of the head."""
    import json

    def run(*extra):
        out = tmp_path / ("off" if extra else "on")
        assert main(["simulate", "--preset", "random3d", "--conditions", "datasheet",
                     "--method", "ours", "--no-figure", "--out", str(out),
                     *extra]) == 0  # fmt: skip
        parts = json.loads((out / "metrics.json").read_text())["clearance"]["parts"]
        return {p["part"]: p["min_m"] for p in parts if p["links"] == "joints"}

    on = run()
    assert on["head"] >= 0.05 and on["trunk"] >= 0.03, on
    assert "the mount itself" not in capsys.readouterr().err  # the documented preset: quiet
    off = run("--clearance", "0")
    assert off["head"] < 0.05, off
    assert main(["posture", "--out", str(tmp_path / "p.png")]) == 0  # where it is all said
    said = capsys.readouterr()
    assert "the mount itself puts link" in said.out + said.err
    assert "chose target" in said.out + said.err


def _z1_setup(say):
    """The Unitree Z1 of example-robot-data as the builder makes it by default (skipped when
    the package is not installed); ``say`` is told what the builder says."""
    from sracomp.app.options import RobotOptions
    from sracomp.app.setup import build_setup
    from sracomp.kinematics.example_arms import EXAMPLE_ROBOT_DATA_ARMS, urdf

    try:
        path = urdf("z1")
    except FileNotFoundError:
        pytest.skip("example-robot-data is not installed")
    _, base, ee = EXAMPLE_ROBOT_DATA_ARMS["z1"]
    return build_setup(RobotOptions(robot=str(path), base_frame=base, ee_frame=ee), say=say,
                       warm=False)  # fmt: skip


def test_a_posture_inside_the_safety_distance_is_warned_of():
    """Unitree Z1 (example-robot-data) on the right shoulder: its best posture keeps its moved
    links 32 mm from the standard wearer, inside keep_clear's d_s = 5 cm — the dampers take
    them out first, at the EE's expense (random3d: 316 mm, against the 59 mm of no compensation),
    so building it says so; the Gen3 lite's (62 mm) is not warned of."""
    from sracomp.app.options import RobotOptions
    from sracomp.app.setup import build_setup

    said: list[str] = []
    _z1_setup(said.append)
    assert any("inside keep_clear's safety distance 0.05 m" in s for s in said), said
    quiet: list[str] = []
    build_setup(RobotOptions(), say=quiet.append, warm=False)
    assert not any("safety distance" in s for s in quiet), quiet


def test_links_that_start_inside_the_safety_distance_get_out_at_the_ees_expense():
    """Unitree Z1 at its clearance posture: a moved link 32 mm from the standard wearer's head
    sweep and 40 mm from the shoulder support, inside d_s on two sides, and from rest one step's
    acceleration cannot give both pairs their escape. Braking to a stop there held the arm
    inside d_s for the whole run (every command zero). Now the pairs get the largest share of
    their escape the step's bounds allow together: with the torso still, every moved link is
    out to d_s within 1.5 s, no pair inside d_s gets nearer on the way, every command within
    the speed and acceleration limits (clearance wins over holding the EE)."""
    from sracomp.compensation.controller import CompensationController
    from sracomp.compensation.methods import get_method, method_config
    from sracomp.motion.trajectory import TorsoSample

    setup = _z1_setup(lambda _: None)
    dt = 1.0 / 60.0
    config = method_config(setup.controller, get_method("ours"), dt=dt)
    c = CompensationController(setup.arm, setup.mount, config, body=setup.body)
    keep = c.body
    d_s = config.body_safety_distance

    def still(k):
        return TorsoSample(k * dt, np.array([0.0, 0.0, 1.3]), np.array([1.0, 0.0, 0.0, 0.0]))

    q = setup.q0.copy()
    c.reset(still(0), q)
    before = keep.distances(q)
    assert before.min() < d_s - 0.01  # the posture starts well inside d_s
    lim = c.limits
    prev = np.zeros(setup.arm.n)
    for k in range(1, int(1.5 / dt)):
        cmd = c.step(still(k), q).copy()
        assert np.all(np.abs(cmd) <= lim.velocity + 1e-9)
        assert np.all(np.abs(cmd - prev) <= lim.acceleration * dt + 1e-6)
        q = q + cmd * dt
        now = keep.distances(q)
        inside = before < d_s
        assert np.all(now[inside] >= before[inside] - 5e-4), (k, now[inside] - before[inside])
        before, prev = now, cmd
    assert before.min() >= d_s - 1e-3, before.min()

"""Scoring a live run from a simulated driver's joint log, against forward kinematics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sracomp.errors import SracompError
from sracomp.evaluation.driver_truth import driver_truth_errors


def test_errors_at_the_torso_stamps_from_the_driver_ticks(setup, tmp_path):
    """The driver's joints move at a constant speed, ticks every 4 ms (monotonic clock); the
    torso stands still at a known pose; the node held the EE where the joints put it at
    system time 1000.010 s (monotonic 10.010: offset 990 s). At that stamp the error is 0; at
    a stamp between two ticks it is the FK of the interpolated joints against the home."""
    arm, mount, q0 = setup.arm, setup.mount, setup.q0
    v = np.linspace(0.2, -0.3, arm.n)
    ticks = [[10.0 + 0.004 * k, *(q0 + v * 0.004 * k).tolist()] for k in range(20)]
    p, q = np.array([0.1, 0.2, 1.3]), np.array([1.0, 0.0, 0.0, 0.0])
    rot = np.eye(3)

    def ee_at(t_mono: float) -> np.ndarray:
        ee_b, ee_r = arm.fk(q0 + v * (t_mono - 10.0))
        return mount.ee_in_world(p, rot, ee_b, ee_r)[0]

    home = ee_at(10.010)
    stamps = [1000.010, 1000.0222, 1000.5]  # the last is after the ticks: left out
    steps = [[0.0, 0.0, s, *p.tolist(), *q.tolist()] for s in stamps]
    (tmp_path / "j.json").write_text(json.dumps({"ticks": ticks}))
    (tmp_path / "s.json").write_text(json.dumps({"home_ee": home.tolist(), "steps": steps}))
    err = driver_truth_errors(str(tmp_path / "j.json"), str(tmp_path / "s.json"), arm, mount,
                              clock_offset=990.0)  # fmt: skip
    assert err.shape == (2,)
    assert err[0] == pytest.approx(0.0, abs=1e-12)
    assert err[1] == pytest.approx(float(np.linalg.norm(ee_at(10.0222) - home)), abs=1e-12)
    assert err[1] > 1e-4
    flipped = driver_truth_errors(str(tmp_path / "j.json"), str(tmp_path / "s.json"), arm,
                                  mount, clock_offset=-990.0)  # fmt: skip
    assert flipped.size == 0  # the stamps then fall nowhere near the ticks


def test_a_missing_or_broken_log_is_one_error(setup, tmp_path):
    (tmp_path / "s.json").write_text("{not json")
    with pytest.raises(SracompError, match="cannot read"):
        driver_truth_errors(str(tmp_path / "none.json"), str(tmp_path / "s.json"), setup.arm,
                            setup.mount)  # fmt: skip


def test_logs_are_written_whole_or_not_at_all(tmp_path):
    from sracomp.app.node.driver import write_joints_log

    path = tmp_path / "j.json"
    assert write_joints_log(str(path), ["a", "b"], [[1.0, 0.1, 0.2]]) is None
    assert json.loads(path.read_text()) == {"joint_names": ["a", "b"], "ticks": [[1.0, 0.1, 0.2]]}
    failed = write_joints_log(str(tmp_path / "no" / "j.json"), ["a"], [])
    assert failed is not None and failed.startswith("cannot write") and "\n" not in failed

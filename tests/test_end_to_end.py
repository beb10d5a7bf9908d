"""Closed-loop simulations: compensation beats 'none' on every preset, the oracle is the floor."""

from __future__ import annotations

import numpy as np
import pytest

from sracomp.evaluation.experiments import run_experiment, run_preset
from sracomp.motion.presets import PRESETS
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.sim.conditions import get_conditions

TRANSLATION = [name for name, p in PRESETS.items() if not p.rotates]
CASES = [(p, c) for p in TRANSLATION for c in ("ideal", "datasheet")]


@pytest.fixture(scope="module")
def results(setup):
    out = {}
    for preset, cond in CASES:
        for method in ("none", "nbm", "rjm", "oracle"):
            out[preset, cond, method] = run_preset(setup, method, preset, get_conditions(cond))
    return out


@pytest.mark.parametrize(("preset", "cond"), CASES)
def test_compensation_reduces_error(results, preset, cond):
    none = results[preset, cond, "none"].run.rms_pos
    nbm = results[preset, cond, "nbm"].run.rms_pos
    rjm = results[preset, cond, "rjm"].run.rms_pos
    oracle = results[preset, cond, "oracle"].run.rms_pos
    assert none > 0.02  # the body really moves the EE (≥ 2 cm RMS)
    assert nbm < 0.4 * none
    assert rjm < 0.2 * none
    # the floor; under ideal conditions RJM gets the suit's exact velocity channel and comes
    # within a few µm of it (its released orientation axis frees the position task)
    assert oracle <= 1.05 * min(nbm, rjm) + 1e-5
    for method in ("none", "nbm", "rjm", "oracle"):
        run = results[preset, cond, method].run
        assert run.position_violations == 0 and run.velocity_violations == 0


@pytest.mark.parametrize("preset", TRANSLATION)
def test_none_moves_the_ee_with_the_body(results, preset):
    res = results[preset, "ideal", "none"].result
    assert np.allclose(res.ee_p - res.ee_p[0], res.torso_p - res.torso_p[0], atol=1e-12)
    assert np.all(res.qdot == 0)


def test_still_torso_leaves_the_ee_still(setup_no_accel):
    # the paper's methods as published (no acceleration limits: with them the open-loop NBM
    # on differenced noisy poses drifts — its clipped commands no longer telescope)
    setup = setup_no_accel
    t = np.linspace(0.0, 8.0, 801)
    p = np.tile([0.3, -0.2, 1.25], (t.size, 1))
    q = np.tile([0.9238795, 0.0, 0.0, 0.3826834], (t.size, 1))  # facing 45° left
    still = TorsoTrajectory(t, p, q, name="still")
    for cond in ("ideal", "datasheet"):
        for method in ("nbm", "nbm_fd", "rjm", "rjm_fd"):
            rec = run_experiment(setup, method, still, get_conditions(cond))
            if cond == "ideal":
                assert rec.run.max_pos < 1e-9
            elif method == "nbm":
                # no position feedback: the EE integrates the suit velocity's white noise, a
                # random walk of 0.01 m/s · √(1/60 s) per step — about 3.5 mm per axis after
                # the 7.5 s since homing (3-D: 6 mm); finite differences telescope instead
                assert 0.001 < rec.run.rms_pos < 0.015
            else:  # only the 1 mm sensor noise moves it
                assert rec.run.rms_pos < 0.003 and rec.run.max_pos < 0.008
            assert rec.run.position_violations == 0


def test_paper_conditions_respect_the_paper_speed_limit(setup):
    rec = run_preset(setup, "rjm", "fb", get_conditions("paper"))
    assert np.max(np.abs(rec.result.qdot)) <= 0.1
    assert rec.run.velocity_violations == 0
    none = run_preset(setup, "none", "fb", get_conditions("paper"))
    assert rec.run.rms_pos < none.run.rms_pos


def test_redundant_arm_compensates(panda):
    from sracomp.app.setup import Setup
    from sracomp.kinematics.mount import Mount

    setup7 = Setup.create(panda, Mount.preset("left"))
    none = run_preset(setup7, "none", "lr", get_conditions("datasheet"))
    rjm = run_preset(setup7, "rjm", "lr", get_conditions("datasheet"))
    assert rjm.run.rms_pos < 0.1 * none.run.rms_pos
    assert rjm.result.q.shape[1] == 7

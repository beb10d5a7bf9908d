"""NBM and RJM: nullspace property, reconstructed rows, released axis, task solution."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from sracomp.compensation.filtering import PseudoInverse
from sracomp.compensation.solvers import NBM, RJM, NoCompensation, TaskState
from sracomp.errors import ConfigError


def make_task(arm, rng) -> TaskState:
    task = TaskState.zeros(arm.n)
    task.q = random_q(arm, rng)
    task.jac = arm.jacobian(task.q)
    task.v_b = rng.normal(size=3) * 0.05
    task.dp_e = rng.normal(size=3) * 0.01
    task.d_eps = rng.normal(size=3) * 0.02
    return task


@pytest.mark.parametrize("arm_name", ["gen3lite", "panda"])
def test_nbm_secondary_lies_in_the_nullspace(arm_name, request, rng):
    arm = request.getfixturevalue(arm_name)
    nbm = NBM(PseudoInverse("svf"), k_o=2.0)
    for _ in range(20):
        task = make_task(arm, rng)
        jv = task.jac[:3]
        sec = nbm.secondary(task)
        assert np.allclose(jv @ sec, 0.0, atol=1e-10)
        # the primary EE velocity is the same with and without the secondary task
        assert np.allclose(jv @ nbm.solve(task), jv @ nbm.primary(task), atol=1e-10)
        assert np.linalg.norm(sec) > 0


def test_nbm_primary_cancels_base_velocity(gen3lite, rng):
    task = make_task(gen3lite, rng)
    nbm = NBM(PseudoInverse("mp"))
    assert np.allclose(task.jac[:3] @ nbm.solve(task), -task.v_b, atol=1e-10)
    fb = NBM(PseudoInverse("mp"), k_p=4.0, position_feedback=True)
    assert np.allclose(task.jac[:3] @ fb.solve(task), -task.v_b + 4.0 * task.dp_e, atol=1e-10)
    assert nbm.name == "nbm" and fb.name == "nbm_fb"


@pytest.mark.parametrize("release", ["x", "y", "z"])
def test_rjm_rows_and_released_axis(release, gen3lite, rng):
    rjm = RJM(PseudoInverse("mp"), k_p=5.0, k_o=(1.0, 2.0, 3.0), release=release)
    kept = [a for a in "xyz" if a != release]
    assert rjm.rows == (0, 1, 2, *(3 + "xyz".index(a) for a in kept))
    task = make_task(gen3lite, rng)
    jmr = rjm.reconstructed_jacobian(task.jac)
    assert jmr.shape == (5, 6)
    assert np.array_equal(jmr[:3], task.jac[:3])
    for row, axis in zip(jmr[3:], kept, strict=True):
        assert np.array_equal(row, task.jac[3 + "xyz".index(axis)])
    qdot = rjm.solve(task)
    # the five kept task rows are met exactly (full row rank), the released one is free
    kept_idx = ["xyz".index(a) for a in kept]
    expected = np.concatenate(
        (-task.v_b + 5.0 * task.dp_e, np.array([1.0, 2.0, 3.0])[kept_idx] * task.d_eps[kept_idx])
    )
    assert np.allclose(jmr @ qdot, expected, atol=1e-10)


def test_rjm_paper_default_releases_wx():
    rjm = RJM(PseudoInverse())
    assert rjm.release == "x" and rjm.rows == (0, 1, 2, 4, 5)
    with pytest.raises(ConfigError):
        RJM(PseudoInverse(), release="w")


def test_rjm_on_redundant_arm(panda, rng):
    task = make_task(panda, rng)
    rjm = RJM(PseudoInverse("mp"))
    qdot = rjm.solve(task)
    assert qdot.shape == (7,)
    assert np.allclose(task.jac[:3] @ qdot, -task.v_b + 5.0 * task.dp_e, atol=1e-10)


def test_none_is_zero(gen3lite, rng):
    assert np.all(NoCompensation(6).solve(make_task(gen3lite, rng)) == 0.0)

"""NBM and RJM kernels: nullspace property, reconstructed rows, released axis, task solution —
checked against the task equations themselves (J x = b), not a second implementation."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from sracomp.compensation import state
from sracomp.compensation.codes import PINV_CODES
from sracomp.compensation.solvers import nbm_solve, rjm_rows, rjm_solve

KP = np.full(3, 5.0)


def make_task(arm, rng):
    task = state.task(arm.n)[0]
    task.q[:] = random_q(arm, rng)
    task.jac[:] = arm.jacobian(task.q)
    task.v_b[:] = rng.normal(size=3) * 0.05
    task.dp_e[:] = rng.normal(size=3) * 0.01
    task.d_eps[:] = rng.normal(size=3) * 0.02
    return task


def nbm(task, pinv="mp", k_o=2.0, feedback=0, k_p=KP):
    out = np.zeros(task.jac.shape[1])
    nbm_solve(task, PINV_CODES[pinv], 0.005, 10.0, 0.01, k_p, np.full(3, k_o), feedback, out,
              state.work(task.jac.shape[1])[0])  # fmt: skip
    return out


def rjm(task, release="x", k_o=(2.0, 2.0, 2.0), pinv="mp"):
    out = np.zeros(task.jac.shape[1])
    rows = np.array(rjm_rows(release))
    rjm_solve(task, rows, PINV_CODES[pinv], 0.005, 10.0, 0.01, KP, np.array(k_o), out,
              state.work(task.jac.shape[1])[0])  # fmt: skip
    return out


@pytest.mark.parametrize("arm_name", ["gen3lite", "panda"])
@pytest.mark.parametrize("pinv", ["svf", "mp"])
def test_nbm_secondary_lies_in_the_nullspace(arm_name, pinv, request, rng):
    arm = request.getfixturevalue(arm_name)
    for _ in range(20):
        task = make_task(arm, rng)
        jv = task.jac[:3]
        full, primary = nbm(task, pinv), nbm(task, pinv, k_o=0.0)
        task.w_b[:] = 0.0
        assert np.allclose(jv @ (full - primary), 0.0, atol=1e-10)  # N ξ0 moves no EE point
        assert np.linalg.norm(full - primary) > 0


def test_nbm_primary_cancels_base_velocity(gen3lite, rng):
    task = make_task(gen3lite, rng)
    assert np.allclose(task.jac[:3] @ nbm(task), -task.v_b, atol=1e-10)
    fb = nbm(task, feedback=1, k_p=np.full(3, 4.0))
    assert np.allclose(task.jac[:3] @ fb, -task.v_b + 4.0 * task.dp_e, atol=1e-10)


@pytest.mark.parametrize("release", ["x", "y", "z"])
def test_rjm_rows_and_released_axis(release, gen3lite, rng):
    kept = [a for a in "xyz" if a != release]
    rows = rjm_rows(release)
    assert rows == (0, 1, 2, *(3 + "xyz".index(a) for a in kept))
    task = make_task(gen3lite, rng)
    qdot = rjm(task, release, k_o=(1.0, 2.0, 3.0))
    # the five kept task rows are met exactly (full row rank), the released one is free
    kept_idx = ["xyz".index(a) for a in kept]
    expected = np.concatenate(
        (-task.v_b + 5.0 * task.dp_e, np.array([1.0, 2.0, 3.0])[kept_idx] * task.d_eps[kept_idx])
    )
    assert np.allclose(task.jac[list(rows)] @ qdot, expected, atol=1e-10)


def test_rjm_paper_default_releases_wx():
    assert rjm_rows("x") == (0, 1, 2, 4, 5)


def test_rjm_on_redundant_arm(panda, rng):
    task = make_task(panda, rng)
    qdot = rjm(task)
    assert qdot.shape == (7,)
    assert np.allclose(task.jac[:3] @ qdot, -task.v_b + 5.0 * task.dp_e, atol=1e-10)

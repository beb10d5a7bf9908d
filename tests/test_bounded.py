"""The bounded least-squares solver of `ours`: the box QP against SciPy's bounded least squares
and the hierarchy against its closed form (independent maths)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

from conftest import random_q
from sracomp.compensation import state
from sracomp.compensation.solvers import bounded_solve, box_qp
from sracomp.compensation.step import solve_builtin
from sracomp.spatial.kernels import njit

K = np.full(3, 1.0)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.sampled_from([6, 7]), width=st.floats(0.01, 1.0))
@example(seed=1199, n=7, width=0.796875)  # ε-flat valley: re-solving at the minimiser cycled
def test_box_qp_matches_scipy_bounded_least_squares(seed, n, width):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(3, n)), rng.normal(size=3)
    lo, hi = -rng.uniform(0, width, n), rng.uniform(0, width, n)
    h, g = a.T @ a + 1e-6 * np.eye(n), -a.T @ b
    x = np.clip(np.zeros(n), lo, hi)
    box_qp(h, g, a, 0, lo, hi, x, state.work(n)[0])
    ref = lsq_linear(np.vstack((a, 1e-3 * np.eye(n))), np.concatenate((b, np.zeros(n))),
                     bounds=(lo, hi), tol=1e-12).x  # fmt: skip
    f = lambda z: 0.5 * z @ h @ z + g @ z  # noqa: E731
    assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
    assert f(x) <= f(ref) + 1e-7  # H has eigenvalues down to ε = 1e-6: a flat valley


def task_for(arm, rng, width):
    task = state.task(arm.n)[0]
    task.q[:] = random_q(arm, rng)
    task.jac[:] = arm.jacobian(task.q)
    task.v_b[:] = rng.normal(size=3) * 0.05
    task.w_b[:] = rng.normal(size=3) * 0.1
    task.dp_e[:] = rng.normal(size=3) * 0.01
    task.d_eps[:] = rng.normal(size=3) * 0.02
    task.lower[:] = -rng.uniform(0.0, width, arm.n)
    task.upper[:] = rng.uniform(0.0, width, arm.n)
    return task


def solve(task):
    out = np.zeros(task.jac.shape[1])
    bounded_solve(task, np.array([0, 1, 2, 4, 5]), K, K, K, False, out,
                  state.work(out.size)[0])  # fmt: skip
    return out


@pytest.mark.parametrize("arm_name", ["gen3lite", "panda"])
def test_without_active_bounds_it_is_the_closed_form_hierarchy(arm_name, request, rng):
    """x = J_v⁺ b_v + N (J_ω N)⁺ (b_ω − J_ω J_v⁺ b_v): position exactly, orientation as well as
    the nullspace allows."""
    arm = request.getfixturevalue(arm_name)
    for _ in range(10):
        task = task_for(arm, rng, 1e3)
        jv, jw = task.jac[:3], task.jac[3:]
        b_v = -task.v_b + task.dp_e
        b_w = task.d_eps - task.w_b
        x1 = np.linalg.pinv(jv) @ b_v
        nullspace = np.eye(arm.n) - np.linalg.pinv(jv) @ jv
        x = x1 + nullspace @ np.linalg.pinv(jw @ nullspace) @ (b_w - jw @ x1)
        got = solve(task)
        assert jv @ got == pytest.approx(b_v, abs=1e-5)  # ε₁ = 1e-6 biases it that little
        assert jw @ got == pytest.approx(jw @ x, abs=1e-4)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31), width=st.floats(0.01, 0.5))
def test_position_is_strictly_first_and_bounds_hold(gen3lite, seed, width):
    rng = np.random.default_rng(seed)
    task = task_for(gen3lite, rng, width)
    x = solve(task)
    assert np.all(x >= task.lower - 1e-12) and np.all(x <= task.upper + 1e-12)
    jv = task.jac[:3]
    b_v = -task.v_b + task.dp_e
    alone = lsq_linear(np.vstack((jv, 1e-3 * np.eye(6))), np.concatenate((b_v, np.zeros(6))),
                       bounds=(task.lower, task.upper), tol=1e-12).x  # fmt: skip
    # the orientation never costs position: level 1's residual is level 1's optimum
    assert np.linalg.norm(jv @ x - b_v) <= np.linalg.norm(jv @ alone - b_v) + 1e-6


def box_optimum(jv, b, lower, upper):
    """Independent level 1: SciPy's bounded least squares for ``min ‖J x − b‖`` in the box."""
    x = lsq_linear(np.vstack((jv, 1e-3 * np.eye(jv.shape[1]))),
                   np.concatenate((b, np.zeros(jv.shape[1]))), bounds=(lower, upper),
                   tol=1e-12).x  # fmt: skip
    return np.linalg.norm(jv @ x - b)


def test_saturated_motion_aims_at_the_reduced_feedback(gen3lite):
    """``k_p_sat``: where −v_B alone is out of the box's reach, level 1 is the optimum for
    b = −v_B + K_P,sat Δp_E; where −v_B is reachable, the optimum for the full K_P target
    (SciPy's bounded least squares as the independent level 1). Both cases occur."""
    rng = np.random.default_rng(7)
    k_sat = np.full(3, 0.2)
    cases = {"motion out of reach": 0, "motion reachable": 0}
    for _ in range(300):
        task = task_for(gen3lite, rng, 0.05)
        task.dp_e[:] = rng.normal(size=3) * 0.05
        task.v_b[:] *= rng.choice([0.02, 1.0])  # a slow base the box can follow, or a fast one
        jv = task.jac[:3]
        out = np.zeros(gen3lite.n)
        wk = state.work(out.size)[0]
        wk.lo_pv[:], wk.hi_pv[:] = task.lower, task.upper  # no acceleration window here
        saturated = bounded_solve(task, np.array([0, 1, 2, 4, 5]), K, k_sat, K, False, out,
                                  wk)  # fmt: skip
        assert np.all(out >= task.lower - 1e-12) and np.all(out <= task.upper + 1e-12)
        b_full, b_sat = -task.v_b + K * task.dp_e, -task.v_b + k_sat * task.dp_e
        reach = np.linalg.norm(jv @ lsq_linear(jv, -task.v_b, bounds=(task.lower, task.upper),
                                               tol=1e-12).x + task.v_b)  # fmt: skip
        if reach > 1e-3 * np.linalg.norm(task.v_b):
            cases["motion out of reach"] += 1
            assert saturated
            best = box_optimum(jv, b_sat, task.lower, task.upper)
            assert np.linalg.norm(jv @ out - b_sat) <= best + 1e-6
        elif reach < 1e-9:
            cases["motion reachable"] += 1
            assert not saturated
            best = box_optimum(jv, b_full, task.lower, task.upper)
            assert np.linalg.norm(jv @ out - b_full) <= best + 1e-6
    assert min(cases.values()) >= 10, cases


@njit
def solver_stage(pr, cs, task, wk):
    """The control step's solver stage on the one-element record arrays (as the controller
    calls the kernels: a record's scalar fields persist only through its array)."""
    solve_builtin(pr[0], cs[0], task[0], wk[0])


def test_the_reduced_feedback_is_held_after_a_saturated_step(gen3lite):
    """``k_p_saturated_hold``: after a step whose motion was out of reach, the next
    ⌈hold / Δt⌉ steps aim at −v_B + K_P,sat Δp_E although their motion is within reach; the
    step after them at the full K_P target again (SciPy's bounded least squares as the
    independent level 1, the control step's solver stage as the code under test)."""
    rng = np.random.default_rng(3)
    n = gen3lite.n
    pr, cs, tk, wk = state.params(), state.ctrl_state(n), state.task(n), state.work(n)
    pr[0].solver, pr[0].dt, pr[0].sat_hold = 4, 1.0 / 60.0, 0.05  # bounded; 3 periods
    pr[0].k_p[:], pr[0].k_p_sat[:], pr[0].k_o[:] = 10.0, 2.0, 1.0
    fast = slow = None

    def miss(task, b):  # how far the box keeps J_v x from b (SciPy)
        jv, box = task.jac[:3], (task.lower, task.upper)
        return np.linalg.norm(jv @ lsq_linear(jv, b, bounds=box, tol=1e-12).x - b)

    # one task whose motion is out of reach, one whose motion and both targets are within it
    while fast is None or slow is None:
        task = task_for(gen3lite, rng, 0.05)
        task.dp_e[:] = rng.normal(size=3) * 0.002
        if miss(task, -task.v_b) > 1e-3 * np.linalg.norm(task.v_b):
            fast = task.copy()
        elif max(miss(task, -task.v_b + k * task.dp_e) for k in (0.0, 2.0, 10.0)) < 1e-9:
            slow = task.copy()
    jv, box = slow.jac[:3], (slow.lower, slow.upper)
    b_full, b_sat = -slow.v_b + 10.0 * slow.dp_e, -slow.v_b + 2.0 * slow.dp_e
    aims = []
    args = [state.kernel_view(a) for a in (pr, cs, tk, wk)]
    for task in [fast, slow, slow, slow, slow, slow]:
        tk[0] = task
        wk[0].lo_pv[:], wk[0].hi_pv[:] = task.lower, task.upper  # no acceleration window
        solver_stage(*args)
        x = wk[0].qdot
        aims.append(
            "sat" if np.linalg.norm(jv @ x - b_sat) <= box_optimum(jv, b_sat, *box) + 1e-6
            else "full" if np.linalg.norm(jv @ x - b_full) <= box_optimum(jv, b_full, *box) + 1e-6
            else "neither"
        )  # fmt: skip
    assert aims[1:] == ["sat", "sat", "sat", "full", "full"]


def test_the_saturation_check_ignores_the_acceleration_window(gen3lite):
    """A motion the speed and position bounds can follow, inside an acceleration window too
    narrow for it this step (the command in force far from it): not 'saturated' — K_P stays
    full (an acceleration-limited step is not a torso outrunning the joints) — and the command
    still keeps to the narrow window."""
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(200):
        task = task_for(gen3lite, rng, 2.0)  # a wide speed box
        task.v_b[:] *= 0.05
        jv = task.jac[:3]
        wk = state.work(gen3lite.n)[0]
        wk.lo_pv[:], wk.hi_pv[:] = task.lower, task.upper
        x = lsq_linear(jv, -task.v_b, bounds=(task.lower, task.upper), tol=1e-12).x
        if np.linalg.norm(jv @ x + task.v_b) > 1e-9:
            continue  # not reachable in the speed box: not this case
        centre = rng.uniform(task.lower, task.upper)
        task.lower[:] = np.maximum(task.lower, centre - 1e-3)  # a narrow acceleration window
        task.upper[:] = np.minimum(task.upper, centre + 1e-3)
        out = np.zeros(gen3lite.n)
        saturated = bounded_solve(task, np.array([0, 1, 2, 4, 5]), K, np.full(3, 0.2), K, False,
                                  out, wk)  # fmt: skip
        assert not saturated
        assert np.all(out >= task.lower - 1e-12) and np.all(out <= task.upper + 1e-12)
        b_full = -task.v_b + K * task.dp_e
        assert np.linalg.norm(jv @ out - b_full) <= box_optimum(jv, b_full, task.lower,
                                                                 task.upper) + 1e-6  # fmt: skip
        checked += 1
    assert checked >= 10

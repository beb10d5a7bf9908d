"""The command's first-order shaping (``command_smoothing``, issue 36): its closed form, the
bounds it leaves to the solver, and the limits it keeps."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import Constant, still
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.compensation.methods import MethodSpec, get_method
from sracomp.evaluation.experiments import run_experiment
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions

DT = 1.0 / 60.0
U = np.array([0.1, -0.05, 0.02, 0.0, 0.03, -0.1])  # rad/s, well inside every bound


def shaped_controller(setup, tau: float, u: np.ndarray) -> CompensationController:
    config = ControllerConfig(solver="hqp", dt=DT, command_smoothing=tau,
                              acceleration_limits=False)  # fmt: skip
    c = CompensationController(setup.arm, setup.mount, config)
    c.solver = Constant(u)
    c.reset(still(0.0), setup.q0)
    return c


@pytest.mark.parametrize("tau", [0.05, 0.5])
def test_a_constant_command_is_reached_as_the_discrete_first_order_lag(setup, tau):
    """From rest, u held: θ̇_k = u (1 − (τ / (τ + Δt))^k), the closed form of the backward-Euler
    lag τ θ̈ + θ̇ = u; with τ = 30 Δt, within 2 % of the continuous 1 − e^{−kΔt/τ} at kΔt = τ
    (the knob is a time constant in seconds)."""
    c = shaped_controller(setup, tau, U)
    q = setup.q0.copy()
    keep = tau / (tau + DT)
    for k in range(1, 40):
        out = c.step(still(k * DT), q).copy()
        assert not c.status.halted
        assert np.allclose(out, U * (1.0 - keep**k), rtol=0.0, atol=1e-12)
        if tau == 0.5 and k == 30:
            assert np.allclose(out, U * (1.0 - np.exp(-1.0)), rtol=0.02, atol=0.0)
        q = q + out * DT


def test_no_shaping_gives_the_solvers_command_at_once(setup):
    c = shaped_controller(setup, 0.0, U)
    assert np.array_equal(c.step(still(DT), setup.q0), U)


def test_a_command_on_a_joints_bound_is_not_shaped(setup):
    """Joint 1 asked for 5 rad/s (over its 1.6 rad/s limit): the solver's command is taken as
    it is — the speed limit on joint 1 and the other joints' commands unshaped."""
    u = U.copy()
    u[0] = 5.0
    c = shaped_controller(setup, 0.05, u)
    out = c.step(still(DT), setup.q0)
    assert out[0] == setup.arm.limits.velocity[0]
    assert np.array_equal(out[1:], u[1:])


def test_shaping_keeps_the_limits_and_lowers_the_command_acceleration(setup):
    """ours on random3d under the datasheet's noise, shaped with τ = Δt: no commanded limit
    exceeded, and the command's acceleration RMS (the index, from the logged commands) lower
    than unshaped."""
    ours = get_method("ours")
    shaped = MethodSpec("ours_shaped", "", (*ours.overrides, ("command_smoothing", DT)))
    traj, cond = make_trajectory("random3d"), get_conditions("datasheet")
    plain = run_experiment(setup, ours, traj, cond).run
    smooth = run_experiment(setup, shaped, traj, cond).run
    assert smooth.position_violations == 0 and smooth.velocity_violations == 0
    assert smooth.rms_command_accel < 0.7 * plain.rms_command_accel
    assert smooth.rms_pos < 1.3 * plain.rms_pos

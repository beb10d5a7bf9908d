"""Joint clamping kernels: limits never exceeded (hypothesis), recover vs paper (freeze) modes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sracomp.compensation.limits import (
    ACCELERATION_CLIPPED,
    HEADROOM,
    POSITION_CLIPPED,
    VELOCITY_CLIPPED,
    clamp,
    velocity_bounds,
)

DT = 1.0 / 60.0


class Limiter:
    """The step's two kernels in sequence, as the controller calls them."""

    def __init__(self, lower, upper, vel, dt, mode="recover", acc=np.inf, hold=0.0):
        n = len(lower)
        self.hold = hold  # position bounds' horizon max(dt, hold); 0: one period
        self.lim = np.vstack((lower, upper, vel, np.broadcast_to(acc, (n,)))).astype(float)
        self.dt, self.mode = dt, 1 if mode == "paper" else 0
        self.activation = np.ones(n)
        self.prev = np.zeros(n)
        self.lo_pv, self.hi_pv = np.zeros(n), np.zeros(n)
        self.lo, self.hi, self.out = np.zeros(n), np.zeros(n), np.zeros(n)
        self.bits = 0

    def apply(self, q, qdot):
        q, qdot = np.asarray(q, float), np.asarray(qdot, float)
        velocity_bounds(self.lim, q, self.prev, self.dt, self.hold, HEADROOM, self.lo_pv,
                        self.hi_pv, self.lo, self.hi)  # fmt: skip
        self.bits = clamp(self.mode, self.lim, q, qdot, self.lo_pv, self.hi_pv, self.lo,
                          self.hi, self.activation, self.out)  # fmt: skip
        self.prev[:] = self.out
        return self.out.copy()


def unit(n=3, vel=1.0, mode="recover"):
    return Limiter(np.full(n, -1.0), np.full(n, 1.0), np.full(n, vel), DT, mode)


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    mode=st.sampled_from(["recover", "paper"]),
    scale=st.floats(0.1, 100.0),
    dt=st.floats(1e-3, 0.1),
    accel=st.sampled_from([np.inf, 0.5, 5.0, 50.0]),
)
def test_limits_never_exceeded(seed, mode, scale, dt, accel):
    """Position, speed and acceleration limits hold whatever the solver asks (a steady push
    towards a limit plus noise), the braking bound stopping the joint in time."""
    rng = np.random.default_rng(seed)
    n = 6
    lower = rng.uniform(-3.0, -0.1, n)
    upper = rng.uniform(0.1, 3.0, n)
    vel = rng.uniform(0.05, 3.0, n)
    limiter = Limiter(lower, upper, vel, dt, mode, accel)
    q = rng.uniform(lower, upper)
    bias = rng.normal(size=n) * scale
    prev = np.zeros(n)
    for _ in range(400):
        cmd = limiter.apply(q, bias + rng.normal(size=n) * scale)
        assert np.all(np.abs(cmd) <= vel)
        if mode == "recover":  # the paper's activation zeroes a joint at once, by design
            assert np.all(np.abs(cmd - prev) <= accel * dt * (1 + 1e-9) + 1e-12)
        prev = cmd
        q = q + cmd * dt
        assert np.all(q >= lower) and np.all(q <= upper)


def test_acceleration_window_and_braking():
    dt, a = 0.01, 2.0
    limiter = Limiter(np.array([-10.0]), np.array([10.0]), np.array([1.0]), dt, acc=a)
    out = [limiter.apply([0.0], [1.0])[0] for _ in range(3)]
    assert out == pytest.approx([0.02, 0.04, 0.06])  # a·Δt per step from rest
    assert limiter.bits & ACCELERATION_CLIPPED
    # near a limit the speed towards it is the braking speed: v Δt + v²/2a = d
    limiter = Limiter(np.array([-1.0]), np.array([0.01]), np.array([5.0]), dt, acc=a)
    limiter.prev[:] = 5.0  # as if it had been moving at full speed
    v = limiter.apply([0.0], [5.0])[0]
    assert v * dt + v * v / (2 * a) == pytest.approx(0.01 * HEADROOM, rel=1e-9)


def test_velocity_clamp_is_per_joint():
    limiter = unit()
    assert limiter.apply(np.zeros(3), [2.0, -0.5, -3.0]) == pytest.approx([1.0, -0.5, -1.0])
    assert limiter.bits & VELOCITY_CLIPPED and not limiter.bits & POSITION_CLIPPED


def drive_to_limit_and_back(mode: str) -> tuple[np.ndarray, np.ndarray]:
    limiter = unit(1, mode=mode)
    q = np.array([0.9])
    for _ in range(30):  # push past the upper limit
        q = q + limiter.apply(q, [1.0]) * DT
    at_limit = q.copy()
    for _ in range(30):  # then ask to come back
        q = q + limiter.apply(q, [-1.0]) * DT
    return at_limit, q


def test_recover_mode_moves_back_into_range():
    at_limit, after = drive_to_limit_and_back("recover")
    assert at_limit[0] == pytest.approx(1.0, abs=1e-9) and at_limit[0] <= 1.0
    assert after[0] < 0.6


def test_paper_mode_freezes_a_joint_that_reached_its_limit():
    at_limit, after = drive_to_limit_and_back("paper")
    assert at_limit[0] == pytest.approx(1.0, abs=1e-9) and at_limit[0] <= 1.0
    assert after[0] == at_limit[0]  # H_i = 0 forever


def test_joint_found_outside_may_only_move_back():
    for mode in ("recover", "paper"):
        limiter = unit(2, mode=mode)
        q = np.array([1.2, -1.1])  # e.g. measured slightly beyond its limits
        assert limiter.apply(q, [0.5, -0.5]) == pytest.approx([0.0, 0.0])
        back = limiter.apply(q, [-0.5, 0.5])
        assert back == pytest.approx([-0.5, 0.5] if mode == "recover" else [0.0, 0.0])


def test_position_bounds_hold_for_the_hold_horizon():
    """With a hold horizon T (a late sample leaves the command in force), q + θ̇ T stays
    within the limits and, with an acceleration limit, the joint can still stop: the closed
    form v T + v²/(2a) ≤ d at the bound."""
    dt, hold, a = 1 / 60, 0.1, 5.0
    lim = Limiter([-1.0], [1.0], [2.0], dt, acc=a, hold=hold)
    lim.prev[:] = 2.0
    for d in (0.5, 0.2, 0.05, 0.01):
        lim.prev[:] = 2.0
        v = lim.apply([1.0 - d], [2.0])[0]
        assert (1.0 - d) + v * hold <= 1.0 + 1e-12
        assert v * hold + v * v / (2 * a) <= d * (1 + 1e-9)
        one = Limiter([-1.0], [1.0], [2.0], dt, acc=a)  # one period only: faster, not safe
        one.prev[:] = 2.0
        assert one.apply([1.0 - d], [2.0])[0] >= v

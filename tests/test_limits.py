"""Joint clamping: limits never exceeded (hypothesis), recover vs paper (freeze) modes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sracomp.compensation.limits import JointLimiter, LimitFlags
from sracomp.errors import ConfigError
from sracomp.kinematics.arm import JointLimits

DT = 1.0 / 60.0


def limits(n: int = 3, vel: float = 1.0) -> JointLimits:
    return JointLimits(np.full(n, -1.0), np.full(n, 1.0), np.full(n, vel))


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    mode=st.sampled_from(["recover", "paper"]),
    scale=st.floats(0.1, 100.0),
    dt=st.floats(1e-3, 0.1),
)
def test_limits_never_exceeded(seed, mode, scale, dt):
    rng = np.random.default_rng(seed)
    n = 6
    lower = rng.uniform(-3.0, -0.1, n)
    upper = rng.uniform(0.1, 3.0, n)
    vel = rng.uniform(0.05, 3.0, n)
    lim = JointLimits(lower, upper, vel)
    limiter = JointLimiter(lim, dt, mode)
    q = rng.uniform(lower, upper)
    bias = rng.normal(size=n) * scale  # a steady push towards a limit, plus noise
    for _ in range(400):
        cmd = limiter.apply(q, bias + rng.normal(size=n) * scale)
        assert np.all(np.abs(cmd) <= vel)
        q = q + cmd * dt
        assert np.all(q >= lower) and np.all(q <= upper)


def test_velocity_clamp_is_per_joint():
    limiter = JointLimiter(limits(), DT)
    out = limiter.apply(np.zeros(3), np.array([2.0, -0.5, -3.0]))
    assert out == pytest.approx([1.0, -0.5, -1.0])
    assert limiter.flags & LimitFlags.VELOCITY


def drive_to_limit_and_back(mode: str) -> tuple[np.ndarray, np.ndarray]:
    limiter = JointLimiter(limits(1), DT, mode)
    q = np.array([0.9])
    for _ in range(30):  # push past the upper limit
        q = q + limiter.apply(q, np.array([1.0])) * DT
    at_limit = q.copy()
    for _ in range(30):  # then ask to come back
        q = q + limiter.apply(q, np.array([-1.0])) * DT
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
        limiter = JointLimiter(limits(2), DT, mode)
        q = np.array([1.2, -1.1])  # e.g. measured slightly beyond its limits
        out = limiter.apply(q, np.array([0.5, -0.5]))
        assert out == pytest.approx([0.0, 0.0])
        back = limiter.apply(q, np.array([-0.5, 0.5]))
        assert back == pytest.approx([-0.5, 0.5] if mode == "recover" else [0.0, 0.0])


def test_activation_reset_and_bad_config():
    limiter = JointLimiter(limits(1), DT, "paper")
    limiter.apply(np.array([1.0]), np.array([0.1]))
    assert limiter.activation[0] == 0.0
    limiter.reset()
    assert limiter.activation[0] == 1.0
    with pytest.raises(ConfigError):
        JointLimiter(limits(), DT, "soft")
    with pytest.raises(ConfigError):
        JointLimiter(limits(), 0.0)

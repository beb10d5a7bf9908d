"""The plausibility gate: a fixed envelope in arrival time, never widened by rejections.

Each test drives the real controller with a torso trajectory whose ground truth is known
(still, or moving at a constant plausible speed) and an injected fault, and asserts what the
standards ask: an implausible sample is never followed, however long it persists.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sracomp.compensation.controller import CompensationController, ControllerConfig, StepStatus
from sracomp.compensation.step import GATE_SLACK_Q
from sracomp.motion.trajectory import TorsoSample

DT = 1 / 60
HOME = np.array([0.0, 0.0, 1.3])
ID = np.array([1.0, 0.0, 0.0, 0.0])


def yaw(angle: float) -> np.ndarray:
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def homed(setup, solver: str = "rjm", **kw) -> CompensationController:
    kw.setdefault("acceleration_limits", False)  # refused samples then get an immediate zero
    c = CompensationController(setup.arm, setup.mount, ControllerConfig(solver=solver, **kw))
    c.reset(TorsoSample(0.0, HOME.copy(), ID.copy()), setup.q0)
    return c


def run(c, setup, poses, t0: float = DT):
    """Step ``c`` through ``poses`` [(p, q)] one period apart; (commands, statuses)."""
    cmds, sts = [], []
    for k, (p, q) in enumerate(poses):
        cmds.append(c.step(TorsoSample(t0 + k * DT, p, q), setup.q0).copy())
        sts.append(c.status)
    return np.array(cmds), sts


@pytest.mark.parametrize("solver", ["rjm", "bounded", "hqp"])
@pytest.mark.parametrize("jump", [1.0, 0.2, 0.07])
def test_position_jump_that_stays_is_never_followed(setup, solver, jump):
    """A step of the torso position that persists for 2 s: every command after it is zero, the
    status says REJECTED_JUMP and then REHOME_REQUIRED (latched). 0.07 m in one 60 Hz period is
    4.2 m/s: above the 3 m/s envelope with its 10 mm slack (0.07 > 0.01 + 3/60)."""
    c = homed(setup, solver)
    still = [(HOME.copy(), ID.copy())] * 10
    jumped = [(HOME + [jump, 0, 0], ID.copy())] * 120
    cmds, sts = run(c, setup, still + jumped)
    assert np.all(cmds[10:] == 0.0)
    assert sts[10] & StepStatus.REJECTED_JUMP
    horizon = c.config.plausibility_horizon
    latched = [k for k, s in enumerate(sts) if s & StepStatus.REHOME_REQUIRED]
    assert latched and (latched[0] - 10) * DT >= horizon - 1e-9
    assert latched[0] == len(sts) - len(latched)  # latched for good
    # returning to the old pose does not unlatch: only re-homing does
    out = c.step(TorsoSample(200 * DT, HOME.copy(), ID.copy()), setup.q0)
    assert np.all(out == 0) and c.status & StepStatus.REHOME_REQUIRED
    c.reset(TorsoSample(201 * DT, HOME.copy(), ID.copy()), setup.q0)
    c.step(TorsoSample(202 * DT, HOME + [0.001, 0, 0], ID.copy()), setup.q0)
    assert not c.status.halted


def test_rejections_do_not_widen_the_envelope(setup):
    """The bound stays the one at the first rejection: with the old growing bound (3 m/s × time
    since the last accepted sample) a 0.15 m step is accepted after 50 ms."""
    c = homed(setup)
    cmds, sts = run(c, setup, [(HOME + [0.15, 0, 0], ID.copy())] * 5)
    assert all(s & StepStatus.REJECTED_JUMP for s in sts) and np.all(cmds == 0)


def test_a_glitch_is_skipped_and_the_motion_followed_again(setup):
    """One-frame position glitch or 180° orientation flip during a real motion: zero while it
    lasts, the motion followed again right after (no re-homing needed)."""
    for glitch in ("position", "flip"):
        c = homed(setup)
        poses = [(HOME + [0.0005 * k, 0, 0], ID.copy()) for k in range(1, 30)]
        p, q = poses[12]
        poses[12] = (p + [1.0, 0, 0], q) if glitch == "position" else (p, yaw(math.pi))
        cmds, sts = run(c, setup, poses)
        assert np.all(cmds[12] == 0) and sts[12] & StepStatus.REJECTED_JUMP
        assert not sts[13].halted and np.any(cmds[13] != 0), glitch


@pytest.mark.parametrize("frames", [1, 5, 60])
@pytest.mark.parametrize("solver", ["rjm", "bounded", "pink"])
def test_orientation_flip_is_never_followed(setup, frames, solver):
    """A 180° flip of the torso quaternion's heading for ``frames`` samples: zero commands all
    along it (a flip that stays latches REHOME_REQUIRED)."""
    c = homed(setup, solver, rotation=True)
    poses = [(HOME.copy(), ID.copy())] * 5 + [(HOME.copy(), yaw(math.pi))] * frames
    cmds, sts = run(c, setup, poses)
    assert np.all(cmds[5:] == 0)
    assert all(s & (StepStatus.REJECTED_JUMP | StepStatus.REHOME_REQUIRED) for s in sts[5:])


def test_plausible_fast_motion_is_followed(setup):
    """The envelope must not refuse a real fast motion: 2.5 m/s and 8 rad/s (inside 3 m/s and
    10 rad/s) are accepted at every step; just above the envelope, rejected."""
    c = homed(setup, rotation=True)
    poses = [(HOME + [2.5 * DT * k, 0, 0], yaw(8.0 * DT * k)) for k in range(1, 20)]
    _, sts = run(c, setup, poses)
    assert not any(s & StepStatus.REJECTED_JUMP for s in sts)
    c = homed(setup, rotation=True)
    _, sts = run(c, setup, [(HOME.copy(), yaw((10.0 * DT + GATE_SLACK_Q) * 1.05))])
    assert sts[0] & StepStatus.REJECTED_JUMP


def test_envelope_counts_in_arrival_time(setup):
    """A sender clock that leaps forward 10 s with the jump does not widen the envelope: the
    arrival (one period later) decides."""
    c = homed(setup)
    c.step(TorsoSample(DT, HOME.copy(), ID.copy()), setup.q0, arrival=DT)
    out = c.step(TorsoSample(10.0, HOME + [1.0, 0, 0], ID.copy()), setup.q0, arrival=2 * DT)
    assert np.all(out == 0) and c.status & (StepStatus.REJECTED_JUMP | StepStatus.INVALID_INPUT)
    # the same leap without an arrival time: the time stamp is all there is, capped by the
    # horizon (3 m/s × 0.1 s = 0.3 m): still rejected
    c = homed(setup)
    c.step(TorsoSample(DT, HOME.copy(), ID.copy()), setup.q0)
    out = c.step(TorsoSample(10.0, HOME + [1.0, 0, 0], ID.copy()), setup.q0)
    assert np.all(out == 0) and c.status & StepStatus.REJECTED_JUMP


def test_arrival_must_advance(setup):
    c = homed(setup)
    c.step(TorsoSample(DT, HOME.copy(), ID.copy()), setup.q0, arrival=1.0)
    c.step(TorsoSample(2 * DT, HOME.copy(), ID.copy()), setup.q0, arrival=1.0)
    assert c.status & StepStatus.INVALID_INPUT


def test_an_implausible_suit_velocity_is_not_followed(setup):
    """The suit's own velocity channel (types 21/22) is judged against the same envelope: a
    linear velocity above 3 m/s or an angular one above 10 rad/s → the sample is refused."""
    for v, w in (([5.0, 0, 0], None), (None, [0, 0, 12.0]), ([1e6, 0, 0], None)):
        c = homed(setup, estimator="sample")
        out = c.step(
            TorsoSample(DT, HOME.copy(), ID.copy(), None if v is None else np.array(v),
                        None if w is None else np.array(w)),
            setup.q0,
        )  # fmt: skip
        assert np.all(out == 0) and c.status & StepStatus.REJECTED_JUMP
    c = homed(setup, estimator="sample")
    c.step(TorsoSample(DT, HOME.copy(), ID.copy(), np.array([2.0, 0, 0])), setup.q0)
    assert not c.status.halted


def run_v(c, setup, samples, t0: float = DT):
    """Step ``c`` through ``samples`` [(p, q, v)] one period apart; (commands, statuses)."""
    cmds, sts = [], []
    for k, (p, q, v) in enumerate(samples):
        cmds.append(c.step(TorsoSample(t0 + k * DT, p, q, v), setup.q0).copy())
        sts.append(c.status)
    return np.array(cmds), sts


@pytest.mark.parametrize("solver", ["rjm", "nbm", "bounded"])
@pytest.mark.parametrize("claim", [2.5, 1.0, 0.3])
def test_a_velocity_channel_that_contradicts_the_poses_is_never_followed(setup, solver, claim):
    """Poses still, the suit's velocity channel claiming ``claim`` m/s for 2 s (the issue's
    2.5 and 1 m/s, and a walk's 0.3): from the first contradicting sample on, every command is
    zero (acceleration limits off: the controlled stop is an immediate zero), the status says
    VELOCITY_CONTRADICTED, and the run of them latches REHOME_REQUIRED."""
    c = homed(setup, solver, estimator="suit")
    zero = np.zeros(3)
    still = [(HOME.copy(), ID.copy(), zero.copy())] * 30
    lie = [(HOME.copy(), ID.copy(), np.array([claim, 0.0, 0.0]))] * 120
    cmds, sts = run_v(c, setup, still + lie)
    # 0.3 m/s is 5 mm over one 60 Hz sample: within what noise and lag allow for one sample,
    # refused from the second (10 mm); 1 m/s and more from the first
    first = 30 if claim >= 1.0 else 31
    assert np.all(cmds[first:] == 0.0)
    assert all(s & StepStatus.VELOCITY_CONTRADICTED for s in sts[first : first + 6])
    assert sts[-1] & StepStatus.REHOME_REQUIRED


def test_a_velocity_channel_that_agrees_is_followed_with_noise_and_lag(setup):
    """A torso swaying ±5 cm at 1 Hz (0.31 m/s peak), poses with 1 mm noise, the velocity
    channel with 0.01 m/s noise and 10 ms behind the poses (the suit conditions' lag): never
    refused."""
    rng = np.random.default_rng(4)
    c = homed(setup, "rjm", estimator="suit")
    samples = []
    for k in range(600):
        t = (k + 1) * DT
        p = HOME + [0.05 * math.sin(2 * math.pi * t), 0.0, 0.0] + rng.normal(0, 0.001, 3)
        v = np.array([0.05 * 2 * math.pi * math.cos(2 * math.pi * (t - 0.01)), 0.0, 0.0])
        samples.append((p, ID.copy(), v + rng.normal(0, 0.01, 3)))
    _, sts = run_v(c, setup, samples)
    assert not any(s.halted for s in sts)


def test_time_stamp_faults_are_refused_and_named(setup):
    """A stamp that advanced more than max_clock_step (0.25 s) beyond its arrival's advance
    (the sender's clock stepped), the same stamp twice and a stamp going back: each refused
    (a zero command, INVALID_INPUT) and named; a stamp 0.2 s ahead (a late burst) passes."""
    from sracomp.compensation.supervision import rejection_reason

    cases = [(10.0, "the sender's clock stepped"), (0.3, "the sender's clock stepped"),
             (DT, "the same time stamp"), (DT / 2, "before the last accepted one")]  # fmt: skip
    for t, words in cases:
        c = homed(setup)
        c.step(TorsoSample(DT, HOME.copy(), ID.copy()), setup.q0, arrival=DT)
        sample = TorsoSample(t, HOME.copy(), ID.copy())
        out = c.step(sample, setup.q0, arrival=2 * DT)
        assert np.all(out == 0) and c.status & StepStatus.INVALID_INPUT, t
        assert words in rejection_reason(c, sample, 2 * DT), t
    c = homed(setup)
    c.step(TorsoSample(DT, HOME.copy(), ID.copy()), setup.q0, arrival=DT)
    c.step(TorsoSample(DT + 0.2, HOME.copy(), ID.copy()), setup.q0, arrival=2 * DT)
    assert not c.status.halted

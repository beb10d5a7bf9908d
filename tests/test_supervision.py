"""One supervision for the simulation loop and the live loop: homing when the wearer stands
still, and — in the simulator too — waiting to re-home after a fault that lasts."""

from __future__ import annotations

import dataclasses

import numpy as np

from sracomp.compensation.codes import StepStatus
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.compensation.supervision import LoopState, Supervisor
from sracomp.motion.sensor import SensorModel
from sracomp.motion.stillness import StillnessDetector
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.sim.kinematic import simulate

RATE = 60.0


def _jump_that_stays(t_jump: float = 3.0, duration: float = 8.0) -> TorsoTrajectory:
    """Still, a 2 cm sway, then the torso 0.5 m away for good (a re-anchored suit) and still."""
    t = np.arange(0.0, duration, 1.0 / 240.0)
    p = np.zeros((t.size, 3))
    p[:, 2] = 1.3
    sway = (t > 1.0) & (t < t_jump)
    p[sway, 1] = 0.02 * np.sin(2 * np.pi * 0.5 * (t[sway] - 1.0))
    p[t >= t_jump, 0] = 0.5
    q = np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
    return TorsoTrajectory(t, p, q, name="jump")


def test_the_simulator_rehomes_after_a_jump_that_stays(setup):
    config = dataclasses.replace(setup.controller, dt=1.0 / RATE)
    ctl = CompensationController(setup.arm, setup.mount, config)
    traj = _jump_that_stays()
    res = simulate(ctl, traj, SensorModel(rate=RATE, noise_pos=0.0, noise_rot=0.0), setup.q0)
    status = res.status
    t = res.control_t
    rehome = np.flatnonzero(status & int(StepStatus.REHOME_REQUIRED))
    assert rehome.size, "the jump that stays must latch REHOME_REQUIRED"
    after = t > t[rehome[0]]
    waiting = after & (status == int(StepStatus.NOT_HOMED))
    assert waiting.any(), "the loop waits for the user to stand still again"
    again = after & ~(status & int(StepStatus.NOT_HOMED | StepStatus.REHOME_REQUIRED)).astype(bool)
    assert again.any(), "it homes again once the user stands still at the new place"
    first_again = t[again][0]
    assert first_again >= t[rehome[0]] + 0.5  # after a whole still window
    # the reference stays the first homing's (one fixed reference for every error)
    assert res.t_home < 1.0
    # the joints never follow the jump: they move less than a sway's worth after it
    k_jump = int(np.searchsorted(res.t, 3.0))
    assert np.max(np.abs(res.q[k_jump:] - res.q[k_jump])) < 0.2


def test_a_supervisor_homes_steps_and_waits_again(setup):
    ctl = CompensationController(setup.arm, setup.mount, ControllerConfig())
    sup = Supervisor(ctl, StillnessDetector(0.5))
    still = [TorsoSample(k / 60, np.array([0.0, 0.0, 1.3]), np.array([1.0, 0, 0, 0]))
             for k in range(40)]  # fmt: skip
    homed_at = next(k for k, s in enumerate(still) if sup.still_enough(s))
    assert 28 <= homed_at <= 31  # half a second at 60 Hz
    sup.home(setup.q0, still[homed_at].t, last=still[homed_at])
    assert sup.running and sup.state == LoopState.RUNNING and ctl.home is not None
    sup.step(TorsoSample(still[homed_at].t + 1 / 60, still[0].p, still[0].q), setup.q0,
             still[homed_at].t + 1 / 60)  # fmt: skip
    assert sup.running
    far = np.array([1.0, 0.0, 1.3])
    t = still[homed_at].t + 2 / 60
    while sup.running:  # a jump that stays: refused until the plausibility horizon
        sup.step(TorsoSample(t, far, still[0].q), setup.q0, t)
        t += 1 / 60
        assert t < still[homed_at].t + 1.0
    assert sup.state == LoopState.WAITING_STILL and ctl.home is None
    assert not sup.still_enough(TorsoSample(t, np.array([np.nan, 0, 0]), still[0].q))

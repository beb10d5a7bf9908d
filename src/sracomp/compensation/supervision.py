"""The supervision both loops share — the simulation loop (:mod:`sracomp.sim.loop`) and the
live loop (:mod:`sracomp.app.loop`): homing once the wearer stands still, the controller's
steps while running, waiting to re-home when a fault lasts (:class:`Supervisor`); and the
loop's states and the statuses its own commands carry, as one enum (:class:`LoopState`).

A :class:`LoopState` is a ``str`` (``StrEnum``): the value is the name, so what reaches a sink,
a datagram, a log or a ROS status is the same text as before, and a front end compares with
``LoopState.RUNNING`` instead of typing ``"RUNNING"``. A command the controller shaped carries
the :class:`~sracomp.compensation.codes.StepStatus` names instead (``OK``, ``VELOCITY_LIMITED``,
…; a refused sample's flags, ``INVALID_INPUT`` …).
"""

from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from sracomp.compensation.codes import StepStatus
from sracomp.compensation.recovery import RETURN_TOLERANCE, Recovery, posture_worse

if TYPE_CHECKING:
    from sracomp.compensation.controller import CompensationController
    from sracomp.motion.stillness import StillnessDetector
    from sracomp.motion.trajectory import TorsoSample
    from sracomp.spatial import FloatArray


class LoopState(StrEnum):
    """Where the loop is (``state``) and why a command it made itself was made (``status``)."""

    WAITING_STILL = "WAITING_STILL"  # waiting for the wearer to stand still (homing)
    WAITING_JOINTS = "WAITING_JOINTS"  # no joint state received yet
    JOINTS_NOT_ANSWERING = "JOINTS_NOT_ANSWERING"  # the joints do not follow the commands
    HOMED = "HOMED"  # the home frame was just recorded
    RETURNING = "RETURNING"  # before a re-home: back to the working posture, slowly
    RUNNING = "RUNNING"  # compensating
    REHOMING = "REHOMING"  # a fault that lasted: re-homing required
    HALTED = "HALTED"  # the controller refused the sample (a controlled stop)
    STALE_INPUT = "STALE_INPUT"  # no valid sample within the watchdog's timeout
    REPEATED = "REPEATED"  # the last command repeated while the next sample is late
    STOPPING = "STOPPING"  # the loop ends: decelerating at the acceleration limits
    STOPPED = "STOPPED"  # the loop ended: zero command


class Supervisor:
    """Homing and re-homing around one controller.

    While :attr:`state` is ``WAITING_STILL`` the loop feeds every sample to
    :meth:`still_enough` (the stillness test, :class:`~sracomp.motion.stillness.
    StillnessDetector`) and, when it says so, calls :meth:`home`: the controller records the
    home frame Σ_H,t0 from the still window's mean (Section IV-B) and the state is
    ``RUNNING``. While running, :meth:`step` is the controller's step; a sample refused for
    the plausibility horizon (``REHOME_REQUIRED``) sends the loop back to waiting (the home
    frame is dropped: the wearer must stand still again), as does :meth:`wait` for a fault the
    loop itself sees (input lost, joints that do not answer, a sender restart).

    Recovery (:mod:`~sracomp.compensation.recovery`): a refused sample, or a stop the loop
    makes for missing input (:meth:`fault`), caps the rejoin's speed at the speed before it
    until the EE has rejoined; before a re-home from a posture worse than the working one (the
    first homing's: joint margin and σ_min) the loop first returns there (:meth:`needs_return`,
    :meth:`return_command`).
    """

    def __init__(
        self,
        controller: CompensationController,
        still: StillnessDetector,
        recovery: Recovery | None = None,
    ) -> None:
        self.controller = controller
        self.still = still
        self.recovery = recovery or Recovery()
        self.state = LoopState.WAITING_STILL
        #: The working posture: the first homing's joints (rad), joint margin (rad), σ_min.
        self.work: tuple[FloatArray, float, float] | None = None
        #: True while the arm returns to the working posture before a re-home.
        self.returning = False

    @property
    def running(self) -> bool:
        """True while compensating (homed, no fault that requires re-homing)."""
        return self.state == LoopState.RUNNING

    def still_enough(
        self, sample: TorsoSample, forced: bool = False, arrival: float | None = None
    ) -> bool:
        """Feed a valid ``sample`` (arrived at ``arrival``, s; default its stamp) to the
        stillness test: True once the wearer has stood still for the window, in stamp and in
        arrival time — or, ``forced``, as soon as the window holds any sample (a take never
        still, homed at a chosen instant)."""
        if not sample.is_valid():
            return False
        return self.still.add(sample, arrival) or (forced and self.still.still_for() > 0)

    def home(self, q: FloatArray, arrival: float, last: TorsoSample) -> None:
        """Record the home frame from the still window (the joints ``q``, rad, at ``arrival``,
        s; ``last``: the newest sample, which the plausibility gate judges the next against)."""
        self.recovery.release(self.controller)
        self.controller.reset(self.still.home_sample(), q, arrival, last=last)
        if self.work is None:
            q = np.array(q, dtype=np.float64)
            self.work = (q, *self.controller.posture_quality(q))
        self.returning = False
        self.state = LoopState.RUNNING

    def needs_return(self, q: FloatArray) -> bool:
        """Before a re-home at joints ``q`` (rad): True while the arm must first return to the
        working posture — its joint margin or σ_min is worse than the working posture's
        (:func:`~sracomp.compensation.recovery.posture_worse`), and, once started, until it
        is back within RETURN_TOLERANCE and at rest. Never before the first homing."""
        if self.work is None:
            return False
        if not self.returning:
            margin, sigma = self.controller.posture_quality(q)
            self.returning = posture_worse(margin, sigma, self.work[1], self.work[2])
            return self.returning
        self.returning = not self._at_work(q) or bool(np.any(self.controller.command_in_force))
        return self.returning

    def _at_work(self, q: FloatArray) -> bool:
        """Every joint within RETURN_TOLERANCE of the working posture (rad)."""
        assert self.work is not None
        return float(np.max(np.abs(np.asarray(q) - self.work[0]))) <= RETURN_TOLERANCE

    def return_command(self, q: FloatArray) -> FloatArray:
        """The return's next command (rad/s) at joints ``q``: towards the working posture at
        the recovery speed, and, once there, the controlled stop to rest."""
        assert self.work is not None
        if self._at_work(q):
            return self.controller.brake()
        return self.controller.move_toward(q, self.work[0], self.recovery.return_speed)

    def fault(self, t: float) -> None:
        """The loop stopped the arm at ``t`` (s) for a fault of its own seeing (missing input):
        the rejoin that follows is capped (:class:`~sracomp.compensation.recovery.Recovery`)."""
        self.recovery.fault(t, self.controller)

    def step(self, sample: TorsoSample, q: FloatArray, arrival: float) -> FloatArray:
        """The controller's command for ``sample`` (rad/s); after a rejection that lasted the
        plausibility horizon the loop waits to re-home (:meth:`wait`)."""
        qdot = self.controller.step(sample, q, arrival)
        status = self.controller.status
        if status & StepStatus.REHOME_REQUIRED:
            self.wait()
        elif status.halted:
            self.recovery.fault(arrival, self.controller)
        else:
            self.recovery.after_step(arrival, qdot, self.controller)
        return qdot

    def wait(self) -> None:
        """Wait for the wearer to stand still again: no home frame, the stillness test anew."""
        self.state = LoopState.WAITING_STILL
        self.controller.home = None
        self.still.reset()
        self.recovery.release(self.controller)


def rejection_reason(
    controller: CompensationController, sample: TorsoSample, arrival: float
) -> str:
    """Why the controller refused ``sample`` (arriving at ``arrival``, s) in its last step, in
    words: the status and, for a refused time stamp, which way the clock went — the same time
    stamp twice, a stamp behind the last accepted one, or one that advanced more than the
    arrivals did (``max_clock_step``: the sender's clock stepped)."""
    status = controller.status
    t_last, a_last = controller.last_accepted
    if status & StepStatus.VELOCITY_CONTRADICTED:
        why = "its velocity channel contradicts its poses"
    elif status & StepStatus.REJECTED_JUMP:
        why = "implausibly far from the last accepted sample"
    elif not status & StepStatus.INVALID_INPUT:
        why = "refused"
    elif not sample.is_valid():
        why = "not a finite pose with a unit quaternion"
    elif sample.t == t_last:
        why = f"the same time stamp as the last accepted sample (t = {sample.t:.6g} s)"
    elif sample.t < t_last:
        why = (
            f"its time stamp is {t_last - sample.t:.3g} s before the last accepted one's "
            "(the sender's clock went back, or a reordered sample)"
        )
    elif arrival <= a_last:
        why = "it arrived no later than the last accepted sample"
    elif sample.t - t_last > arrival - a_last + controller.config.max_clock_step:
        why = (
            f"its time stamp advanced {sample.t - t_last:.3g} s in "
            f"{arrival - a_last:.3g} s of arrivals (the sender's clock stepped)"
        )
    else:
        why = "joint readings outside their limits, or refused by the estimator"
    return f"sample rejected ({status}: {why})"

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

from sracomp.compensation.codes import StepStatus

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
    """

    def __init__(self, controller: CompensationController, still: StillnessDetector) -> None:
        self.controller = controller
        self.still = still
        self.state = LoopState.WAITING_STILL

    @property
    def running(self) -> bool:
        """True while compensating (homed, no fault that requires re-homing)."""
        return self.state == LoopState.RUNNING

    def still_enough(self, sample: TorsoSample, forced: bool = False) -> bool:
        """Feed a valid ``sample`` to the stillness test: True once the wearer has stood still
        for the window — or, ``forced``, as soon as the window holds any sample (a take never
        still, homed at a chosen instant)."""
        if not sample.is_valid():
            return False
        return self.still.add(sample) or (forced and self.still.still_for() > 0)

    def home(self, q: FloatArray, arrival: float, last: TorsoSample) -> None:
        """Record the home frame from the still window (the joints ``q``, rad, at ``arrival``,
        s; ``last``: the newest sample, which the plausibility gate judges the next against)."""
        self.controller.reset(self.still.home_sample(), q, arrival, last=last)
        self.state = LoopState.RUNNING

    def step(self, sample: TorsoSample, q: FloatArray, arrival: float) -> FloatArray:
        """The controller's command for ``sample`` (rad/s); after a rejection that lasted the
        plausibility horizon the loop waits to re-home (:meth:`wait`)."""
        qdot = self.controller.step(sample, q, arrival)
        if self.controller.status & StepStatus.REHOME_REQUIRED:
            self.wait()
        return qdot

    def wait(self) -> None:
        """Wait for the wearer to stand still again: no home frame, the stillness test anew."""
        self.state = LoopState.WAITING_STILL
        self.controller.home = None
        self.still.reset()

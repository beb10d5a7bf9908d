"""The supervisory loop's states and the statuses its commands carry, as one enum.

A :class:`LoopState` is a ``str`` (``StrEnum``): the value is the name, so what reaches a sink,
a datagram, a log or a ROS status is the same text as before, and a front end compares with
``LoopState.RUNNING`` instead of typing ``"RUNNING"``. A command the controller shaped carries
the :class:`~sracomp.compensation.codes.StepStatus` names instead (``OK``, ``VELOCITY_LIMITED``,
…; a refused sample's flags, ``INVALID_INPUT`` …).
"""

from __future__ import annotations

from enum import StrEnum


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

"""What the controller hands to whatever moves the arm."""

from __future__ import annotations

from dataclasses import dataclass

from sracomp.spatial import FloatArray


@dataclass(frozen=True)
class JointCommand:
    """A joint velocity command, to be held until the next one.

    Attributes:
        seq: sequence number (0, 1, ...).
        t: time stamp of the torso sample it answers (s, the source's clock), or of the
            watchdog check that produced it.
        qdot: joint velocities (rad/s), in the arm's joint order.
        status: the controller's status name (``OK``, ``VELOCITY_LIMITED``, ...) or the live
            loop's state (``WAITING_STILL``, ``STALE_INPUT``, ...).
        reason: a human-readable sentence when the command is zero for safety, else ``""``.
        q: the joint positions the command was computed at (rad), when known.
    """

    seq: int
    t: float
    qdot: FloatArray
    status: str
    reason: str = ""
    q: FloatArray | None = None

    @property
    def is_zero(self) -> bool:
        """True when every joint velocity is exactly zero."""
        return not bool((self.qdot != 0.0).any())

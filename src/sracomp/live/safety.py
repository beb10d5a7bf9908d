"""Pure state machines of the live loop: the input watchdog (standing-still detection is
:mod:`sracomp.motion.stillness`, shared with the simulation loop).

No sockets, no clocks of their own: they are fed times, so they are tested deterministically.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from sracomp.compensation.controller import INPUT_TIMEOUT
from sracomp.errors import ConfigError


class InputState(Enum):
    """What the watchdog thinks of the input stream."""

    FRESH = "fresh"
    STALE = "stale"  # no valid sample for longer than the timeout: command zero
    LOST = "lost"  # no valid sample for longer than the re-home time: re-home first


@dataclass
class Watchdog:
    """Time since the last valid sample, in the loop's clock (s).

    Attributes:
        timeout: after this long without a valid sample the command is zero (default 100 ms).
        rehome_after: after this long the home frame is stale and must be recorded again
            (default 2 s).
    """

    timeout: float = INPUT_TIMEOUT
    rehome_after: float = 2.0
    last_valid: float | None = None

    def __post_init__(self) -> None:
        if not (0.0 < self.timeout <= self.rehome_after):
            raise ConfigError("watchdog needs 0 < timeout <= rehome_after")

    def feed(self, now: float) -> None:
        """A valid sample arrived at ``now``."""
        self.last_valid = now

    def state(self, now: float) -> InputState:
        """The input state at ``now``."""
        if self.last_valid is None:
            return InputState.LOST
        age = now - self.last_valid
        if age > self.rehome_after:
            return InputState.LOST
        if age > self.timeout:
            return InputState.STALE
        return InputState.FRESH

    def deadline(self) -> float | None:
        """When the input turns stale if nothing valid arrives (loop clock), or None."""
        return None if self.last_valid is None else self.last_valid + self.timeout

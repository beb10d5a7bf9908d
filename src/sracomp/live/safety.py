"""Pure state machines of the live loop: standing-still detection and the input watchdog.

No sockets, no clocks of their own: they are fed times, so they are tested deterministically.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import Enum

import numpy as np

from sracomp.compensation.controller import INPUT_TIMEOUT
from sracomp.errors import ConfigError
from sracomp.motion.trajectory import TorsoSample


class StillnessDetector:
    """True once the torso has stayed within ``tolerance`` (m) of its mean for ``window`` (s).

    Times are the samples' own time stamps. :meth:`mean_sample` is the average the home frame
    is recorded from.
    """

    def __init__(self, window: float = 1.0, tolerance: float = 0.01) -> None:
        if not (window > 0.0 and tolerance > 0.0):
            raise ConfigError("still window and tolerance must be > 0")
        self.window = float(window)
        self.tolerance = float(tolerance)
        self._samples: deque[TorsoSample] = deque()
        #: Consecutive samples whose time stamp did not advance (a stuck or backwards clock).
        self.stuck = 0

    def reset(self) -> None:
        """Forget every sample."""
        self._samples.clear()
        self.stuck = 0

    def add(self, sample: TorsoSample) -> bool:
        """Add a sample; True if the user has now stood still for the whole window."""
        if self._samples and not sample.t > self._samples[-1].t:
            self._samples.clear()  # time went backwards: the source restarted
            self.stuck += 1
        else:
            self.stuck = 0
        self._samples.append(sample)
        while len(self._samples) > 1 and sample.t - self._samples[1].t >= self.window:
            self._samples.popleft()
        return self.is_still()

    def is_still(self) -> bool:
        """Window covered and every sample within tolerance of the mean position."""
        if len(self._samples) < 2 or self._samples[-1].t - self._samples[0].t < self.window:
            return False
        p = np.array([s.p for s in self._samples])
        return bool(np.max(np.linalg.norm(p - p.mean(axis=0), axis=1)) <= self.tolerance)

    def still_for(self) -> float:
        """How long the samples in hand span (s), a progress hint while waiting."""
        return self._samples[-1].t - self._samples[0].t if len(self._samples) > 1 else 0.0

    def samples(self) -> list[TorsoSample]:
        """The samples of the current window."""
        return list(self._samples)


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

"""Pure state machines of the live loop: the input watchdog (standing-still detection is
:mod:`sracomp.motion.stillness`, shared with the simulation loop).

No sockets, no clocks of their own: they are fed times, so they are tested deterministically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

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


@dataclass
class JointResponse:
    """Do the measured joints follow the commands? Two checks on the readings (the loop's
    clock, s):

    * **frozen**: new readings that repeat the same positions to the last bit for
      ``frozen_time`` while the commands in force asked some joint to move ``frozen_motion``
      meanwhile — a ``/joint_states`` publisher repeating a stale message, a driver whose
      feedback stopped. A moving joint's encoder changes within one reading; 50 ms and 2 mrad
      let a stop begin well inside 150 ms of the freeze.
    * **not following**: over each ``window``, the displacement the commands asked of each
      joint, ∫ q̇ dt (rad, signed), against the displacement measured. A joint asked to move at
      least ``min_motion`` that moved less than ``fraction`` of it, or the other way, does not
      answer: a driver that stopped listening, a joint in its brake. A real drive's tracking
      lag (tens of ms) costs well under half of a 0.3 s window's motion.

    ``read_at`` (:meth:`check`): when the reading arrived; with it, only readings that are new
    count for the frozen check (a joint-state stream slower than the torso's repeats none)."""

    window: float = 0.3
    min_motion: float = 0.03
    fraction: float = 0.3
    frozen_time: float = 0.05
    frozen_motion: float = 0.002
    _t0: float | None = None
    _t: float = 0.0
    _q0: np.ndarray | None = None
    _asked: np.ndarray | None = None
    _qdot: np.ndarray | None = None
    _same_q: np.ndarray | None = None  # the readings that repeat, since _same_t
    _same_t: float = 0.0
    _same_asked: np.ndarray | None = None  # |∫ q̇ dt| asked since the readings last changed
    _read_at: float | None = None
    _same_reads: int = 0
    #: Why the last joint reported did not answer (words).
    why: str = ""

    def reset(self) -> None:
        """Start over (homing, a stop)."""
        self._t0 = None
        self._same_q = None

    def _frozen(self, now: float, q: np.ndarray, read_at: float | None, dt: float) -> int | None:
        new = read_at is None or read_at != self._read_at
        self._read_at = read_at
        if self._same_q is None or np.any(q != self._same_q):
            self._same_q, self._same_t, self._same_reads = q.copy(), now, 0
            self._same_asked = np.zeros_like(q)
            return None
        assert self._same_asked is not None and self._qdot is not None
        self._same_asked += np.abs(self._qdot) * dt
        self._same_reads += new
        if self._same_reads < 2 or now - self._same_t < self.frozen_time - 1e-9:
            return None
        k = int(np.argmax(self._same_asked))
        return k if self._same_asked[k] >= self.frozen_motion else None

    def check(
        self, now: float, q: np.ndarray, qdot: np.ndarray, read_at: float | None = None
    ) -> int | None:
        """Feed the joints measured at ``now`` (arrived at ``read_at``, if known) and the
        command in force from now on; the index of a joint that did not answer, or None."""
        q = np.asarray(q, dtype=np.float64)
        if self._t0 is None:
            self._t0, self._t, self._q0 = now, now, q.copy()
            self._asked = np.zeros_like(self._q0)
            self._qdot = np.array(qdot, dtype=np.float64)
            self._same_q = None
            self._frozen(now, q, read_at, 0.0)
            return None
        dt = max(now - self._t, 0.0)
        frozen = self._frozen(now, q, read_at, dt)
        self._asked += self._qdot * dt
        self._t = now
        self._qdot = np.array(qdot, dtype=np.float64)
        if frozen is not None:
            self.why = (
                f"repeated the same reading for {1000 * (now - self._same_t):.0f} ms while the "
                f"commands asked it to move {1000 * self._same_asked[frozen]:.1f} mrad (a frozen "
                "joint state)"
            )
            return frozen
        if now - self._t0 < self.window:
            return None
        moved = q - self._q0
        asked = self._asked
        big = np.abs(asked) >= self.min_motion
        answered = moved * np.sign(asked) >= self.fraction * np.abs(asked)
        self._t0, self._q0, self._asked = now, q.copy(), np.zeros_like(asked)
        bad = np.flatnonzero(big & ~answered)
        if not len(bad):
            return None
        self.why = (
            f"did not follow the commands over {self.window:g} s (moved "
            f"{1000 * moved[bad[0]]:.0f} of {1000 * asked[bad[0]]:.0f} mrad: a driver not "
            "listening, a joint in its brake)"
        )
        return int(bad[0])


#: A stream may run at most this much faster than the controller's rate: each command changes
#: by at most a·Δt and moves a joint at most its limit distance for the *nominal* Δt, so
#: commands coming faster than planned would exceed the acceleration limits by the same factor.
#: A slower stream is accepted: its commands change less often than planned (within the limits),
#: and lost or skipped samples make any stream look slower — refusing those would stop a loop
#: for a network that drops datagrams.
STREAM_FASTER = 1.25


def check_stream_rate(interval: float, dt: float) -> None:
    """Refuse a stream whose sample interval ``interval`` (s, the median of its stamps'
    differences: loss only lengthens it) is shorter than the controller's period ``dt`` (s)
    allows: raises :class:`~sracomp.errors.ConfigError` naming both rates. ``nan`` (not
    measured) passes."""
    if math.isnan(interval):
        return
    if interval * STREAM_FASTER < dt:
        raise ConfigError(
            f"the torso stream runs at {1.0 / interval:.4g} Hz but the controller was set for "
            f"{1.0 / dt:.4g} Hz (its acceleration and position limits are applied per "
            f"{1000 * dt:.4g} ms period): set the rate to the stream's (--rate / rate "
            "parameter)"
        )

"""Gentle recovery after a fault: the rejoin's speed cap and the slow return to the working
posture before a re-home (issue 35, beyond the paper).

**Rejoin.** After any fault that stopped the arm while the home frame stays (a gap in the
input shorter than the re-home time, a refused sample), the torso has moved on while the arm
stood: the EE error is the whole way the torso went meanwhile, and the controller would
close it at the joints' limits (1.6 rad/s on the Gen3 lite) — a jerk of the arm the wearer did
not make. :class:`Recovery` caps every joint's speed at the speed in force before the fault
(the peak ‖θ̇‖∞ of the ``window`` s of commands before it) or ``min_speed``, whichever is
higher, until the EE has rejoined — ‖Δp_E‖ ≤ ``tolerance`` and its orientation error within
``rotation_tolerance`` (the position closes first, and a rejoin at capped speed leaves the
orientation behind: 10° after a 1 s gap in a 5 cm sway, whose catch-up at full speed would
exceed the speed before the fault) — or for ``release_after`` s into the rejoin; then the cap
rises linearly to the arm's own limits over ``release_time`` s.
The command still ramps from zero at the acceleration limits (the controller's clamp).

**Return.** A re-home records the home frame wherever the arm stands; after a long gap or a
torso that went far, that can be near a joint limit or a singularity, and the next sway then
needs the joints' limits. :func:`posture_worse` compares a posture's joint margin and σ_min
with the working posture's (the first homing's); the loop then first returns the arm to the
working posture at ``return_speed`` (:meth:`~sracomp.compensation.controller.
CompensationController.move_toward`) and homes there.

Pure: fed times (s) and commands (rad/s), no clocks.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from sracomp.compensation.controller import CompensationController
    from sracomp.spatial import FloatArray

#: Defaults (see :class:`Recovery`): the lowest rejoin cap (rad/s), the window the speed before
#: a fault is taken over (s), the EE distance that counts as rejoined (m), and the release.
RECOVERY_SPEED = 0.2
#: The return to the working posture's joint speed cap (rad/s): 1.5 rad of travel in 6 s.
RETURN_SPEED = 0.3
RECOVERY_WINDOW = 1.0
REJOIN_TOLERANCE = 0.005
REJOIN_ROTATION_TOLERANCE = 0.02  # rad (1.1°): the orientation, second in the hierarchy, too
RELEASE_AFTER = 2.0
RELEASE_TIME = 2.0
#: A posture is worse than the working one when its smallest joint margin (rad) is below
#: this fraction of the working posture's, or its σ_min(J_v) (m/rad) below this fraction.
POSTURE_FRACTION = 0.8
#: The return is done when every joint is within this of the working posture (rad).
RETURN_TOLERANCE = 0.01


@dataclass
class Recovery:
    """The rejoin's speed cap after a fault (module docstring). Times in the loop's clock (s).

    Attributes:
        min_speed: the lowest cap (rad/s): a wearer still before the fault still rejoins.
        return_speed: the return to the working posture's speed cap (rad/s).
        window: the speed before the fault is the peak ‖θ̇‖∞ over this long (s).
        tolerance: rejoined once ‖Δp_E‖ is at most this (m) …
        rotation_tolerance: … and the EE orientation error 2‖Δε‖ at most this (rad).
        release_after: not rejoined this long (s) into the rejoin, the cap rises anyway: …
        release_time: … linearly to the arm's own limits over this long (s), from the
            rejoin (or that time) on.
    """

    min_speed: float = RECOVERY_SPEED
    return_speed: float = RETURN_SPEED
    window: float = RECOVERY_WINDOW
    tolerance: float = REJOIN_TOLERANCE
    rotation_tolerance: float = REJOIN_ROTATION_TOLERANCE
    release_after: float = RELEASE_AFTER
    release_time: float = RELEASE_TIME
    cap: float | None = None  # rad/s while engaged, else None
    rejoin_from: float | None = None  # the first capped step's time (s)
    ramp_from: float | None = None  # when the cap began to rise (s)
    #: Faults that engaged the cap, and the highest cap used (rad/s), for reports.
    engagements: int = 0
    _recent: deque[tuple[float, float]] = field(default_factory=deque)

    @property
    def engaged(self) -> bool:
        return self.cap is not None

    def speed_before(self) -> float:
        """The peak ‖θ̇‖∞ (rad/s) of the commands of the last ``window`` s observed."""
        return max((s for _, s in self._recent), default=0.0)

    def fault(self, t: float, controller: CompensationController) -> None:
        """A fault stopped the arm at ``t``: cap the rejoin (once per fault: a fault that goes
        on keeps the cap it started with)."""
        if self.cap is None:
            self.cap = max(self.speed_before(), self.min_speed)
            self.rejoin_from = self.ramp_from = None
            self.engagements += 1
            controller.cap_speed(self.cap)

    def release(self, controller: CompensationController) -> None:
        """The arm's own limits again (rejoined, or the loop re-homes)."""
        if self.cap is not None:
            self.cap = None
            controller.cap_speed(None)

    def after_step(self, t: float, qdot: FloatArray, controller: CompensationController) -> None:
        """A compensating command ``qdot`` (rad/s) at ``t``: remembered while not recovering;
        while recovering, the cap is released once rejoined, or raised after the time."""
        if self.cap is None:
            self._recent.append((t, float(np.max(np.abs(qdot))) if len(qdot) else 0.0))
            while self._recent and self._recent[0][0] < t - self.window:
                self._recent.popleft()
            return
        if self.rejoin_from is None:
            self.rejoin_from = t  # the rejoin starts with the first step after the fault
        if self.ramp_from is None:
            rejoined = (float(np.linalg.norm(controller.dp_e)) <= self.tolerance
                        and 2.0 * float(np.linalg.norm(controller.d_eps))
                        <= self.rotation_tolerance)  # fmt: skip
            if not rejoined and t - self.rejoin_from < self.release_after:
                return
            self.ramp_from = t
        rise = (t - self.ramp_from) / self.release_time
        if rise >= 1.0:
            self.release(controller)
            return
        top = float(np.max(controller.limits.velocity))
        controller.cap_speed(self.cap + (top - self.cap) * rise)


def posture_worse(
    margin: float, sigma: float, work_margin: float, work_sigma: float,
    fraction: float = POSTURE_FRACTION,
) -> bool:  # fmt: skip
    """True when a posture with joint margin ``margin`` (rad) and σ_min ``sigma`` (m/rad) is
    worse than the working posture's (``work_margin``, ``work_sigma``) by more than
    ``fraction``: the loop returns to the working posture before re-homing there."""
    return margin < fraction * work_margin or sigma < fraction * work_sigma

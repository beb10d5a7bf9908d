"""The joint positions a live loop controls from when it has no joint state of its own (the
commands integrated: open loop, or the simulated arm of ``sracomp run --simulate``), and the
joints a measured state is advanced to by the commands applied since it arrived."""

from __future__ import annotations

from collections import deque

import numpy as np

from sracomp.compensation.controller import CompensationController
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import FloatArray, quat_to_matrix

#: Commands the integrated arm remembers for :meth:`IntegratedArm.rebase` (at 100 Hz, 0.32 s:
#: more than a joint state may be old before the loop refuses it).
APPLIED_KEPT = 32


class IntegratedArm:
    """Joint positions obtained by integrating the commands (the simulated arm).

    A command is held from the moment it is applied until the next one (zero-order hold), in
    the loop's clock. Positions never leave the limits: the controller's clamp bounds each
    command for its nominal period, and the integration is clipped to the limits in case a
    period runs long.
    """

    def __init__(self, controller: CompensationController, q0: FloatArray) -> None:
        self.controller = controller
        self.q = np.array(q0, dtype=np.float64)
        self._qdot = np.zeros_like(self.q)
        self._t: float | None = None
        self._ws = controller.arm.workspace()
        # the commands applied lately: (loop clock s, rad/s), for :meth:`rebase`
        self._applied: deque[tuple[float, FloatArray]] = deque(maxlen=APPLIED_KEPT)

    def advance(self, now: float) -> None:
        """Integrate the command in force up to ``now``."""
        if self._t is not None and now > self._t:
            lim = self.controller.limits
            self.q = np.clip(self.q + self._qdot * (now - self._t), lim.lower, lim.upper)
        self._t = now

    def apply(self, qdot: FloatArray, now: float) -> None:
        """Hold ``qdot`` from ``now`` on."""
        self.advance(now)
        self._qdot = np.array(qdot, dtype=np.float64)
        self._applied.append((now, self._qdot))

    def _moved(self, since: float) -> FloatArray:
        """∫ q̇ dt (rad) of the commands applied, from ``since`` up to the time :meth:`advance`
        last reached (zero-order hold, each from the moment it was applied; before the
        oldest command kept: nothing)."""
        end = self._t if self._t is not None else since
        moved = np.zeros_like(self.q)
        for t0, qdot in reversed(self._applied):  # newest first: usually one or two
            if end > max(t0, since):
                moved += qdot * (end - max(t0, since))
            if t0 <= since:
                break
            end = t0
        return moved

    def rebase(self, q: FloatArray, at: float) -> None:
        """The joints were measured at ``q`` (rad) at ``at`` (loop clock, s, at most the time
        :meth:`advance` last reached): from there, add the motion of the commands applied
        since — where the arm is now if it follows them, as a velocity-controlled drive does."""
        lim = self.controller.limits
        self.q = np.clip(np.asarray(q, dtype=np.float64) + self._moved(at), lim.lower, lim.upper)

    def q_at(self, t: float) -> FloatArray:
        """The joints (rad) at ``t`` (loop clock, s, at most the time :meth:`advance` last
        reached): the present ones less the commands' motion since ``t``."""
        lim = self.controller.limits
        return np.clip(self.q - self._moved(t), lim.lower, lim.upper)

    @property
    def command(self) -> FloatArray:
        """The command in force (rad/s)."""
        return self._qdot

    def ee_world(self, sample: TorsoSample, q: FloatArray | None = None) -> FloatArray:
        """EE position in Σ_I for the torso pose of ``sample`` and joints ``q`` (default: now)."""
        arm, mount = self.controller.arm, self.controller.mount
        arm.update_pose(self.q if q is None else q, self._ws)
        p, _ = mount.ee_in_world(sample.p, quat_to_matrix(sample.q), self._ws.p, self._ws.rot)
        return p

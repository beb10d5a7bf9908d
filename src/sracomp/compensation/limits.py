"""Joint clamping (the paper's Section IV-D) that keeps every command within the joint limits.

Per step, with joint positions θ (rad), command θ̇ (rad/s) and control period Δt (s):

1. velocity clamp, the paper's per-joint saturation: ``θ̇_i ← clip(θ̇_i, −θ̇_i,lim, θ̇_i,lim)``;
2. position bound: ``θ̇_i ← clip(θ̇_i, v_lo,i, v_hi,i)`` with
   ``v_lo = clip((θ_min − θ)/Δt, −θ̇_lim, 0)`` and ``v_hi = clip((θ_max − θ)/Δt, 0, θ̇_lim)``, so
   ``θ + θ̇ Δt`` stays in ``[θ_min, θ_max]`` (the headroom is shrunk by 1e-12 relative so rounding
   never crosses a limit) and a joint found outside may move back in but not further out;
3. activation ``H = diag(H_i)``, output ``H θ̇``:

   * ``"paper"`` mode: ``H_i = 1`` while ``θ_min < θ_i < θ_max``, else 0. The paper's rule, as
     written, lets the last step overshoot the limit; step 2 makes that step land on the limit
     instead, and from then on H_i = 0: the joint stays frozen for the rest of the run.
   * ``"recover"`` mode (default): ``H_i = 1`` always; step 2 alone keeps the joint in range and
     lets it move back as soon as the task asks.
"""

from __future__ import annotations

from enum import IntFlag

import numpy as np

from sracomp.errors import ConfigError
from sracomp.kinematics.arm import JointLimits
from sracomp.spatial import FloatArray

CLAMP_MODES = ("recover", "paper")
HEADROOM = 1.0 - 1e-12


class LimitFlags(IntFlag):
    """Which limit shaped the last command."""

    NONE = 0
    VELOCITY = 1
    POSITION = 2
    FROZEN = 4


class JointLimiter:
    """Applies the joint clamp and activation matrix to a joint-velocity command.

    Args:
        limits: the joint limits (positions rad, speeds rad/s).
        dt: control period Δt (s): the command is held for Δt.
        mode: ``"recover"`` (default) or ``"paper"``.
    """

    def __init__(self, limits: JointLimits, dt: float, mode: str = "recover") -> None:
        if mode not in CLAMP_MODES:
            raise ConfigError(f"clamp mode must be one of {', '.join(CLAMP_MODES)}, not {mode!r}")
        if not dt > 0.0:
            raise ConfigError(f"control period must be > 0, got {dt}")
        self.limits = limits
        self.dt = float(dt)
        self.mode = mode
        n = limits.lower.shape[0]
        self.activation = np.ones(n)  # the diagonal of H
        self.flags = LimitFlags.NONE
        self._lo = np.empty(n)
        self._hi = np.empty(n)
        self._out = np.empty(n)
        self._vel = np.empty(n)

    def reset(self) -> None:
        """All joints active again (H = E)."""
        self.activation[:] = 1.0
        self.flags = LimitFlags.NONE

    def velocity_bounds(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Per-joint bounds ``(v_lo, v_hi)`` (rad/s) that keep ``q + v Δt`` within the limits.

        The returned arrays are internal buffers, valid until the next call.
        """
        lim = self.limits
        np.subtract(lim.lower, q, out=self._lo)
        self._lo *= HEADROOM / self.dt
        np.clip(self._lo, -lim.velocity, 0.0, out=self._lo)
        np.subtract(lim.upper, q, out=self._hi)
        self._hi *= HEADROOM / self.dt
        np.clip(self._hi, 0.0, lim.velocity, out=self._hi)
        return self._lo, self._hi

    def apply(self, q: FloatArray, qdot: FloatArray) -> FloatArray:
        """The limited command ``H θ̇`` (rad/s) for joints at ``q``; an internal buffer."""
        lim = self.limits
        out, vel = self._out, self._vel
        np.clip(qdot, -lim.velocity, lim.velocity, out=vel)
        flags = LimitFlags.VELOCITY if np.any(vel != qdot) else LimitFlags.NONE
        lo, hi = self.velocity_bounds(q)
        np.clip(vel, lo, hi, out=out)
        bound = out != vel
        if np.any(bound):
            flags |= LimitFlags.POSITION
        if self.mode == "paper":
            self.activation[(q <= lim.lower) | (q >= lim.upper)] = 0.0
            out *= self.activation
            # A step cut short by the position bound lands on the limit: freeze it from now on.
            self.activation[bound] = 0.0
            if np.any(self.activation == 0.0):
                flags |= LimitFlags.FROZEN
        self.flags = flags
        return out

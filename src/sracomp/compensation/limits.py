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

The kernels here are the one implementation (the controller's step calls them).
"""

from __future__ import annotations

from sracomp.compensation.linalg import njit

CLAMP_MODES = ("recover", "paper")
HEADROOM = 1.0 - 1e-12
#: Which limit shaped a command (bits returned by :func:`clamp`).
VELOCITY_CLIPPED, POSITION_CLIPPED, FROZEN = 1, 2, 4


@njit
def velocity_bounds(lim, q, dt, headroom, lo, hi):
    """Per-joint bounds ``lo ≤ θ̇ ≤ hi`` (rad/s) that keep ``q + θ̇ Δt`` within the position
    limits and θ̇ within the speed limits; ``lim`` rows are lower, upper, speed."""
    factor = headroom / dt
    for k in range(q.shape[0]):
        x = (lim[0, k] - q[k]) * factor
        lo[k] = min(max(x, -lim[2, k]), 0.0)
        x = (lim[1, k] - q[k]) * factor
        hi[k] = min(max(x, 0.0), lim[2, k])


@njit
def clamp(mode, lim, q, qdot, lo, hi, activation, out):
    """The limited command ``H θ̇`` into ``out`` (steps 1–3 above; ``mode`` 1 is the paper's
    freezing activation). Returns the bits VELOCITY_CLIPPED | POSITION_CLIPPED | FROZEN."""
    bits = 0
    frozen = False
    for k in range(q.shape[0]):
        vk = min(max(qdot[k], -lim[2, k]), lim[2, k])
        if vk != qdot[k]:
            bits |= VELOCITY_CLIPPED
        ok = min(max(vk, lo[k]), hi[k])
        bound = ok != vk
        if bound:
            bits |= POSITION_CLIPPED
        if mode == 1:
            if q[k] <= lim[0, k] or q[k] >= lim[1, k]:
                activation[k] = 0.0
            ok = ok * activation[k]
            if bound:
                activation[k] = 0.0
            frozen = frozen or activation[k] == 0.0
        out[k] = ok
    if frozen:
        bits |= FROZEN
    return bits

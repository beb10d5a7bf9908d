"""Joint clamping (the paper's Section IV-D) that keeps every command within the joint limits.

Per step, with joint positions θ (rad), command θ̇ (rad/s) and control period Δt (s):

1. velocity clamp, the paper's per-joint saturation: ``θ̇_i ← clip(θ̇_i, −θ̇_i,lim, θ̇_i,lim)``;
2. position bound: ``θ̇_i ← clip(θ̇_i, v_lo,i, v_hi,i)`` with
   ``v_lo = clip((θ_min − θ)/T, −θ̇_lim, 0)`` and ``v_hi = clip((θ_max − θ)/T, 0, θ̇_lim)``, so
   ``θ + θ̇ T`` stays in ``[θ_min, θ_max]`` (the headroom is shrunk by 1e-12 relative so rounding
   never crosses a limit) and a joint found outside may move back in but not further out.
   ``T = max(Δt, hold)`` is the longest a command may stay in force: a late or lost sample
   leaves it in force until the next one or the watchdog's timeout (``hold``, default 0.1 s),
   not just one period — with ``T = Δt`` a sample 10 ms late let a joint run past its limit.
   With an acceleration limit a the bound towards a limit at distance d is also the braking
   speed ``−aT + √((aT)² + 2ad)``, so the joint can always stop in time;
2b. acceleration bound (beyond the paper): ``θ̇_i`` within ``θ̇_prev ± a Δt`` of the command in
   force, intersected with step 2's window — where the two do not meet (a limit reached
   faster than a allows), the position and speed bounds win;
3. activation ``H = diag(H_i)``, output ``H θ̇``:

   * ``"paper"`` mode: ``H_i = 1`` while ``θ_min < θ_i < θ_max``, else 0. The paper's rule, as
     written, lets the last step overshoot the limit; step 2 makes that step land on the limit
     instead, and from then on H_i = 0: the joint stays frozen for the rest of the run.
   * ``"recover"`` mode (default): ``H_i = 1`` always; step 2 alone keeps the joint in range and
     lets it move back as soon as the task asks.

The kernels here are the one implementation (the controller's step calls them).
"""

from __future__ import annotations

import math

import numpy as np

from sracomp.compensation.codes import CLAMP_CODES
from sracomp.spatial.kernels import njit

CLAMP_PAPER = CLAMP_CODES["paper"]
#: The position bounds' headroom factor: shrunk by 1e-12 relative, so rounding never puts
#: θ + θ̇T past a limit.
HEADROOM = 1.0 - 1e-12


#: Which limit shaped a command (bits returned by :func:`clamp`).
VELOCITY_CLIPPED, POSITION_CLIPPED, FROZEN, ACCELERATION_CLIPPED = 1, 2, 4, 8


@njit
def _braking(d, a, dt):
    """Largest speed towards a limit ``d`` away that can still stop within it at deceleration
    ``a`` (after this step's Δt at that speed): ``v Δt + v²/(2a) ≤ d``."""
    if not math.isfinite(a):
        return math.inf
    ad = a * dt
    return -ad + math.sqrt(ad * ad + 2.0 * a * max(d, 0.0))


@njit
def velocity_bounds(lim, q, prev, dt, hold, headroom, lo_pv, hi_pv, lo, hi):
    """Per-joint bounds (rad/s): ``lo_pv ≤ θ̇ ≤ hi_pv`` keep ``q + θ̇ T`` within the position
    limits for ``T = max(Δt, hold)`` s (and able to brake before them) and θ̇ within the speed
    limits; ``lo ≤ θ̇ ≤ hi`` also keep it within ``prev ± aΔt``. ``lim`` rows: lower, upper,
    speed, acceleration."""
    horizon = max(dt, hold)
    factor = headroom / horizon
    for k in range(q.shape[0]):
        a = lim[3, k]
        x = max((lim[0, k] - q[k]) * factor,
                -_braking(headroom * (q[k] - lim[0, k]), a, horizon))  # fmt: skip
        lo_pv[k] = min(max(x, -lim[2, k]), 0.0)
        x = min((lim[1, k] - q[k]) * factor, _braking(headroom * (lim[1, k] - q[k]), a, horizon))
        hi_pv[k] = min(max(x, 0.0), lim[2, k])
        lo_a = prev[k] - a * dt
        hi_a = prev[k] + a * dt
        lo[k] = max(lo_pv[k], lo_a)
        hi[k] = min(hi_pv[k], hi_a)
        if lo[k] > hi[k]:  # the acceleration window misses the safe one: safety first
            if lo_a > hi_pv[k]:
                lo[k] = hi[k] = hi_pv[k]
            else:
                lo[k] = hi[k] = lo_pv[k]


@njit
def brake(lim, prev, dt, out):
    """The next command of a controlled stop into ``out`` (rad/s): each joint's command in
    force ``prev`` brought towards zero by at most its acceleration limit × Δt (at once to zero
    where it has none). A stop never needs more room than the position bounds of step 2 kept
    for it: v Δt + v²/(2a) ≤ d before gives the same after one braking step."""
    for k in range(prev.shape[0]):
        a = lim[3, k]
        step = a * dt if math.isfinite(a) else math.inf
        v = prev[k]
        out[k] = 0.0 if abs(v) <= step else v - math.copysign(step, v)


def stop_periods(lim: np.ndarray, prev: np.ndarray, dt: float) -> int:
    """How many commands the controlled stop (:func:`brake`, one per period ``dt``) sends from
    the command in force ``prev`` (rad/s), the last of them the zero: ``max_i ⌈|θ̇_i| / (a_i
    Δt)⌉`` (1 for a moving joint without an acceleration limit, 0 when ``prev`` is zero)."""
    n = 0
    for k in range(prev.shape[0]):
        v, a = abs(float(prev[k])), float(lim[3, k])
        if v > 0.0:
            n = max(n, math.ceil(v / (a * dt) - 1e-9) if math.isfinite(a) else 1)
    return n


def joint_margin(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """The smallest distance of any joint from either of its limits (rad)."""
    return float(np.min(np.minimum(q - lower, upper - q)))


def watchdog_stop_start(n: int, dt: float, timeout: float) -> float:
    """When (s after the last valid sample) a watchdog with ``timeout`` (s) begins the
    controlled stop of ``n`` braking periods ``dt`` (s) so that its zero comes by the timeout:
    ``timeout − (n − 1) Δt``, never before half the timeout (a late sample or two must not
    stop the arm)."""
    return max(timeout - max(n - 1, 0) * dt, 0.5 * timeout)


def zero_after(speed: float, accel: float, dt: float, timeout: float) -> float:
    """When (s after the last valid sample) the watchdog's zero command comes for a joint at
    ``speed`` (rad/s) braking at ``accel`` (rad/s²), one command per ``dt`` (s):
    ``max(timeout, timeout/2 + (n − 1) Δt)`` with ``n = ⌈v / (a Δt)⌉`` — the stop time the
    docs and ``sracomp info`` state (the loop's own scheduling adds up to one period)."""
    lim = np.array([[0.0], [0.0], [np.inf], [accel]])
    n = stop_periods(lim, np.array([speed]), dt)
    return watchdog_stop_start(n, dt, timeout) + max(n - 1, 0) * dt


@njit
def clamp(mode, lim, q, qdot, lo_pv, hi_pv, lo, hi, activation, out):
    """The limited command ``H θ̇`` into ``out`` (steps 1–3 above; ``mode`` 1 is the paper's
    freezing activation). Returns the bits VELOCITY_CLIPPED | POSITION_CLIPPED | FROZEN |
    ACCELERATION_CLIPPED."""
    bits = 0
    frozen = False
    for k in range(q.shape[0]):
        vk = min(max(qdot[k], -lim[2, k]), lim[2, k])
        if vk != qdot[k]:
            bits |= VELOCITY_CLIPPED
        safe = min(max(vk, lo_pv[k]), hi_pv[k])
        bound = safe != vk
        if bound:
            bits |= POSITION_CLIPPED
        ok = min(max(safe, lo[k]), hi[k])
        if ok != safe:
            bits |= ACCELERATION_CLIPPED
        if mode == CLAMP_PAPER:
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

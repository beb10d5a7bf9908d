"""Evaluation indices: the paper's (Section V-B) and sracomp's own.

Paper's indices, on ρ_E (the absolute EE position from the optical tracker, here the simulated
ground truth in Σ_I, m) over the evaluation window (every sample after the initial window
t ≤ t_init, t_init = 3 s):

* ``ρ̄_Eχ`` — mean of ρ_Eχ (χ ∈ x, y, z);
* ``s_χ`` — its sample standard deviation (n − 1 in the denominator);
* ``e_χ = |ρ̄_Eχ − ρ̄_EIχ|`` — mean EE position error, ρ̄_EIχ the mean over the initial window;
* ``D_E = ‖(e_x, e_y, e_z)‖ / ‖(e_x,max, e_y,max, e_z,max)‖`` with
  ``e_χ,max = max_i |ρ̄_Eχ − ρ_Eχ(i)|``.

sracomp's own, over the same window: RMS and max of the 3-D EE position error
``‖p_E(t) − p_E*‖`` (m) and the RMS EE orientation error (deg), both from the pose the controller
holds — its homing target p_E*, Q_E* (the home torso estimate ∘ mount ∘ the EE at homing; for a
run that starts still the EE pose at t = 0 up to the homing window's noise) — not from the first
logged pose, which a wearer moving while the arm homes would make wrong; peak joint speed
(rad/s); counts of joint position and joint speed limit violations (must be 0).
``attenuation = RMS(none) / RMS(method)`` needs the ``none`` run and is computed by the
comparison.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from sracomp.compensation.controller import REFUSED_INPUT, StepStatus
from sracomp.errors import TrajectoryError
from sracomp.kinematics.arm import JointLimits
from sracomp.spatial import FloatArray

AXIS_NAMES = ("x", "y", "z")
INITIAL_WINDOW = 3.0


@dataclass(frozen=True)
class PaperIndices:
    """The paper's indices per axis (m), in Σ_I axes, and D_E (dimensionless)."""

    rho_initial: tuple[float, float, float]
    rho_mean: tuple[float, float, float]
    s: tuple[float, float, float]
    e: tuple[float, float, float]
    e_max: tuple[float, float, float]
    d_e: float


def paper_indices(t: FloatArray, rho: FloatArray, t_init: float = INITIAL_WINDOW) -> PaperIndices:
    """ρ̄_Eχ, s_χ, e_χ, e_χ,max and D_E of EE positions ``rho`` (M, 3) at times ``t`` (s)."""
    init = t <= t_init
    win = ~init
    if not np.any(init) or np.count_nonzero(win) < 2:
        raise TrajectoryError(
            f"the paper's indices need samples in the initial window t <= {t_init} s and at "
            "least two after it; the motion is too short"
        )
    rho_i = rho[init].mean(axis=0)
    rho_w = rho[win]
    rho_m = rho_w.mean(axis=0)
    s = rho_w.std(axis=0, ddof=1)
    e = np.abs(rho_m - rho_i)
    e_max = np.max(np.abs(rho_m - rho_w), axis=0)
    den = float(np.linalg.norm(e_max))
    d_e = float(np.linalg.norm(e)) / den if den > 0.0 else 0.0

    def tup(a: FloatArray) -> tuple[float, float, float]:
        return (float(a[0]), float(a[1]), float(a[2]))

    return PaperIndices(tup(rho_i), tup(rho_m), tup(s), tup(e), tup(e_max), d_e)


@dataclass(frozen=True)
class RunIndices:
    """sracomp's indices of one run (SI units; errors in m and deg)."""

    rms_pos: float
    max_pos: float
    rms_rot_deg: float
    peak_joint_speed: float
    peak_speed_ratio: float
    position_violations: int
    velocity_violations: int
    actual_peak_speed_ratio: float | None = None  # physics: measured joint speed / limit
    rms_command_accel: float = 0.0  # rad/s², RMS of the command's change per second
    sign_reversals_per_s: float = 0.0  # joint commands changing sign, per second (all joints)
    rms_pos_in_reach: float = math.nan  # m, rms_pos over the rows the arm could reach


def orientation_error_deg(q: FloatArray, q_ref: FloatArray) -> FloatArray:
    """Angle (deg) between each quaternion row of ``q`` (M, 4) and ``q_ref`` (4,), all w,x,y,z."""
    c = np.clip(np.abs(q @ q_ref), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(c))


def count_violations(q: FloatArray, qdot: FloatArray, limits: JointLimits) -> tuple[int, int]:
    """Rows where any joint is outside its position limits / above its speed limit (strict)."""
    pos = np.any((q < limits.lower) | (q > limits.upper), axis=1)
    vel = np.any(np.abs(qdot) > limits.velocity, axis=1)
    return int(np.count_nonzero(pos)), int(np.count_nonzero(vel))


def run_indices(
    t: FloatArray,
    ee_p: FloatArray,
    ee_q: FloatArray,
    q: FloatArray,
    qdot: FloatArray,
    limits: JointLimits,
    t_init: float = INITIAL_WINDOW,
    ref_p: FloatArray | None = None,
    ref_q: FloatArray | None = None,
) -> RunIndices:
    """sracomp's indices of a run logged at times ``t`` (see the module docstring), errors
    from the homing target ``ref_p``/``ref_q`` (default: the first logged pose)."""
    win = t > t_init
    p0 = ee_p[0] if ref_p is None or not np.all(np.isfinite(ref_p)) else ref_p
    q0 = ee_q[0] if ref_q is None or not np.all(np.isfinite(ref_q)) else ref_q
    err = np.linalg.norm(ee_p - p0, axis=1)[win]
    rot = orientation_error_deg(ee_q, q0)[win]
    speed = np.abs(qdot)
    pos_v, vel_v = count_violations(q, qdot, limits)
    accel, reversals = command_smoothness(t, qdot, t_init)
    return RunIndices(
        rms_pos=float(math.sqrt(np.mean(err**2))),
        max_pos=float(np.max(err)),
        rms_rot_deg=float(math.sqrt(np.mean(rot**2))),
        peak_joint_speed=float(np.max(speed)),
        peak_speed_ratio=float(np.max(speed / limits.velocity)),
        position_violations=pos_v,
        velocity_violations=vel_v,
        rms_command_accel=accel,
        sign_reversals_per_s=reversals,
    )


def successive_commands(t: FloatArray, qdot: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The commands of a log that holds each command until the next (rows ``t``, s; ``qdot``,
    rad/s): the first row and every row where a new command took over, with their times."""
    change = np.any(qdot[1:] != qdot[:-1], axis=1)
    idx = np.concatenate(([0], np.flatnonzero(change) + 1))
    return t[idx], qdot[idx]


def command_smoothness(t: FloatArray, qdot: FloatArray, t_init: float) -> tuple[float, float]:
    """How jumpy the command is after ``t_init``: the RMS of its change per second between
    successive commands (rad/s², over joints and time) and how often a joint's command
    changes sign (per second, all joints together; exact zeros do not count as a sign)."""
    keep = t > t_init
    tt, cmd = t[keep], qdot[keep]
    if len(tt) < 3:
        return 0.0, 0.0
    ct, cq = successive_commands(tt, cmd)
    if len(ct) < 2:
        return 0.0, 0.0
    acc = np.diff(cq, axis=0) / np.diff(ct)[:, None]
    signs = np.sign(cq)
    flips = 0
    for j in range(cq.shape[1]):
        s = signs[:, j][signs[:, j] != 0]
        flips += int(np.count_nonzero(s[1:] != s[:-1]))
    duration = float(tt[-1] - tt[0])
    return float(np.sqrt(np.mean(acc**2))), flips / duration if duration > 0 else 0.0


@dataclass(frozen=True)
class DamperActivity:
    """How the wearer's clearance shaped a run (``keep_clear``; issue 37), after the
    evaluation start: ``held_s`` seconds whose command the clearance changed
    (``CLEARANCE_HELD``), ``near_s`` seconds with a constrained link nearer than the safety
    distance (``BODY_NEAR``), and the EE position error RMS (m) over the rows whose command in
    force was held and over the others (nan where there are none)."""

    held_s: float
    near_s: float
    rms_pos_held: float
    rms_pos_free: float


def damper_activity(t: FloatArray, ee_p: FloatArray, ref_p: FloatArray, control_t: FloatArray,
                    status: np.ndarray, t_eval: float) -> DamperActivity:  # fmt: skip
    """:class:`DamperActivity` of a run logged at ``t`` (s) with the true EE ``ee_p`` (m) and
    its reference ``ref_p``, the control steps at ``control_t`` (s) with their ``status``
    bits; each step counts until the next (the last: the median period)."""
    st = np.asarray(status, dtype=np.int64)
    ct = np.asarray(control_t, dtype=np.float64)
    if len(ct) == 0:
        return DamperActivity(0.0, 0.0, math.nan, math.nan)
    period = float(np.median(np.diff(ct))) if len(ct) > 1 else 0.0
    span = np.diff(ct, append=ct[-1] + period)
    after = ct >= t_eval
    held = (st & int(StepStatus.CLEARANCE_HELD)) != 0
    near = (st & int(StepStatus.BODY_NEAR)) != 0
    step = np.searchsorted(ct, t, side="right") - 1  # the command in force at each row
    row_held = np.where(step >= 0, held[np.maximum(step, 0)], False)
    win = t > t_eval
    err = np.linalg.norm(ee_p - ref_p, axis=1)

    def rms(mask: np.ndarray) -> float:
        return float(np.sqrt(np.mean(err[mask] ** 2))) if np.any(mask) else math.nan

    return DamperActivity(float(np.sum(span[held & after])), float(np.sum(span[near & after])),
                          rms(win & row_held), rms(win & ~row_held))  # fmt: skip


@dataclass(frozen=True)
class InputFaults:
    """Where the controller refused its input (the arm held still instead of compensating):
    ``rejected`` steps outside the plausibility envelope, ``invalid`` malformed steps,
    ``rehome_required_at`` the time (s) a rejection run lasted long enough to require
    re-homing (None if never), ``rehomed_at`` when the loop homed again after it, the wearer
    standing still (None: never, no compensation after it), and the ``spans`` [t0, t1] (s) of
    consecutive steps after the first homing that did not compensate (refused, or waiting to
    re-home). The EE errors over these spans are those of an arm that was not compensating."""

    rejected: int
    invalid: int
    rehome_required_at: float | None
    spans: tuple[tuple[float, float], ...]
    rehomed_at: float | None = None

    @property
    def any(self) -> bool:
        """True when some input was refused."""
        return bool(self.spans)

    def summary(self) -> str:
        """One line for the user ('' when nothing was refused)."""
        if not self.any:
            return ""
        span = sum(t1 - t0 for t0, t1 in self.spans)
        text = (
            f"warning: the controller refused {self.rejected} implausible and {self.invalid} "
            f"invalid torso sample(s) over {len(self.spans)} span(s) ({span:.2f} s, first at "
            f"{self.spans[0][0]:.2f} s); the arm held still there, not compensating"
        )
        if self.rehome_required_at is not None:
            text += f"; a jump that stayed required re-homing at {self.rehome_required_at:.2f} s"
            text += (
                ": no compensation after it" if self.rehomed_at is None
                else f", re-homed at {self.rehomed_at:.2f} s once the wearer stood still"
            )  # fmt: skip
        return text


def input_faults(t: FloatArray, status: np.ndarray, dt: float) -> InputFaults:
    """The :class:`InputFaults` of a run logged at control times ``t`` (s) with StepStatus
    bits ``status``; ``dt`` (s) the control period, the length each halted step counts."""
    st = np.asarray(status, dtype=np.int64)
    waiting = (st & int(StepStatus.NOT_HOMED)) != 0
    homed = np.flatnonzero(~waiting)
    after_first = np.arange(st.size) > (homed[0] if homed.size else st.size)
    halted = ((st & int(REFUSED_INPUT)) != 0) | (waiting & after_first)
    rehome = np.flatnonzero(st & int(StepStatus.REHOME_REQUIRED))
    rehomed = None
    if len(rehome):
        again = np.flatnonzero(~halted & (np.arange(st.size) > rehome[0]) & ~waiting)
        rehomed = float(t[again[0]]) if again.size else None
    spans: list[tuple[float, float]] = []
    edges = np.flatnonzero(np.diff(np.concatenate(([0], halted.astype(np.int8), [0]))))
    for i0, i1 in zip(edges[::2], edges[1::2], strict=True):
        spans.append((float(t[i0]), float(t[i1 - 1] + dt)))
    return InputFaults(
        rejected=int(np.count_nonzero(st & int(StepStatus.REJECTED_JUMP))),
        invalid=int(np.count_nonzero(st & int(StepStatus.INVALID_INPUT))),
        rehome_required_at=float(t[rehome[0]]) if len(rehome) else None,
        spans=tuple(spans),
        rehomed_at=rehomed,
    )


def indices_dict(paper: PaperIndices, run: RunIndices) -> dict[str, object]:
    """Both sets as one JSON-ready mapping."""
    return {"paper": asdict(paper), "run": asdict(run)}

"""Every option of the compensation controller, declared once.

Each field of :class:`ControllerConfig` carries its unit, its help line, its valid range or
choices (checked at construction, :func:`sracomp.config.check_options`) and the field of the
kernels' parameter record that holds it (``kernel``, with ``encode`` where the kernel holds a
derived value). The record's layout (:data:`sracomp.compensation.state.PARAM_FIELDS`) and its
filling (:func:`sracomp.compensation.state.params_of`) are generated from these declarations;
the Kalman/IMM tuning (:class:`~sracomp.compensation.estimation.KalmanTuning`) takes its
defaults and checks from them too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from sracomp.compensation.codes import (
    AXES,
    CLAMP_MODES,
    ESTIMATORS,
    PINV_METHODS,
    SOLVER_CODES,
    SOLVERS,
)
from sracomp.config import check_options, option
from sracomp.errors import ConfigError

#: The input watchdog's default timeout (s): after this long without a valid sample the
#: command is a controlled stop — live (:class:`~sracomp.app.safety.Watchdog`) and in the
#: simulation loop alike; the position bounds hold at least this long (``limit_hold``).
INPUT_TIMEOUT = 0.1
Gain = float | tuple[float, float, float]


def gain3(value: Gain) -> np.ndarray:
    """A feedback gain as 3 values (one per axis; a scalar for all three)."""
    return np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()


def _saturated_gain(value: float, config: Any) -> np.ndarray:
    return np.minimum(gain3(config.k_p), value)  # K_P under saturation never exceeds K_P


def check_svf_shape(sigma0: float, nu: float) -> None:
    """SVF's shape factor must satisfy σ0 ≤ υ ≤ 2/σ0 (Section IV-C: otherwise f(σ) dips
    below σ0); ConfigError otherwise."""
    if not (nu >= sigma0 and sigma0 * nu <= 2.0):
        raise ConfigError(
            f"SVF shape factor nu={nu} must satisfy sigma0 <= nu <= 2/sigma0 "
            "(otherwise f(sigma) dips below sigma0)"
        )


@dataclass(frozen=True)
class ControllerConfig:
    """Every parameter of the compensation controller, with its unit and valid range."""

    #: Keys of earlier releases, for a one-line error that names the new one.
    RENAMED_KEYS: ClassVar[dict[str, str]] = {"method": "solver"}

    solver: str = option("rjm", "", "solver: none | nbm | rjm | bounded | hqp | pink",
                         choices=SOLVERS, kernel="solver",
                         encode=lambda v, _c: SOLVER_CODES[v])  # fmt: skip
    dt: float = option(1.0 / 60.0, "s", "control period (the command is held this long), > 0",
                       low=0.0, above=True, kernel="dt")  # fmt: skip
    k_p: Gain = option(5.0, "1/s", "EE position feedback gain K_P (scalar or 3 values), >= 0",
                       low=0.0, kernel="k_p", encode=lambda v, _c: gain3(v))  # fmt: skip
    k_o: Gain = option(2.0, "1/s", "EE orientation feedback gain K_O (scalar or 3 values), >= 0",
                       low=0.0, kernel="k_o", encode=lambda v, _c: gain3(v))  # fmt: skip
    k_p_saturated: float = option(
        math.inf,
        "1/s",
        "bounded solver: K_P while the torso moves faster than the joints can follow "
        "(at most k_p; inf: k_p), >= 0",
        low=0.0, finite=False, kernel="k_p_sat", encode=_saturated_gain,
    )  # fmt: skip
    k_p_saturated_hold: float = option(
        0.0,
        "s",
        "bounded solver: keep k_p_saturated this long (counted in periods of dt) after the "
        "last step that needed it, so the gain does not alternate from step to step, >= 0",
        low=0.0, kernel="sat_hold",
    )  # fmt: skip
    position_feedback: bool = option(
        False, "", "NBM only: add K_P Δp_E to the primary task (the paper's NBM has none)",
        kernel="feedback",
    )  # fmt: skip
    rjm_release: str = option(
        "x", "", "RJM: orientation axis released (x | y | z | auto; the paper: x)",
        choices=(*AXES, "auto"), kernel="auto_release", encode=lambda v, _c: int(v == "auto"),
    )  # fmt: skip
    pinv: str = option("svf", "", "pseudo-inverse: svf | dls | mp", choices=PINV_METHODS,
                       kernel="pinv")  # fmt: skip
    sigma0: float = option(0.005, "m/rad", "SVF minimum singular value σ0, > 0",
                           low=0.0, above=True, kernel="sigma0")  # fmt: skip
    nu: float = option(10.0, "", "SVF shape factor υ, σ0 <= υ <= 2/σ0", kernel="nu")
    damping: float = option(0.01, "m/rad", "DLS damping factor λ, > 0",
                            low=0.0, above=True, kernel="damping")  # fmt: skip
    clamp: str = option("recover", "", "joint clamping: recover (default) | paper (freeze)",
                        choices=CLAMP_MODES, kernel="clamp")  # fmt: skip
    estimator: str = option(
        "fd", "", "torso motion estimate: fd | sample | suit (its velocity channel) | kalman | imm",
        choices=ESTIMATORS, kernel="estimator",
    )  # fmt: skip
    rotation: bool = option(
        False, "", "compensate torso rotation (full floating-base model); false assumes P1",
        kernel="rotation",
    )  # fmt: skip
    predict: bool = option(
        False, "", "predict the torso past the sensor latency and over the control period",
        kernel="predict",
    )  # fmt: skip
    latency: float = option(0.0, "s", "sensor latency to predict past (with predict), >= 0",
                            low=0.0, kernel="latency")  # fmt: skip
    kf_process_pos: float = option(0.1, "m²/s⁵", "Kalman white-jerk PSD of the position, > 0",
                                   low=0.0, above=True, kernel="q_pos")  # fmt: skip
    kf_meas_pos: float = option(0.001, "m", "Kalman position measurement noise, > 0",
                                low=0.0, above=True, kernel="r_pos")  # fmt: skip
    kf_process_rot: float = option(0.03, "rad²/s⁵", "Kalman white-jerk PSD of the rotation, > 0",
                                   low=0.0, above=True, kernel="q_rot")  # fmt: skip
    kf_meas_rot: float = option(0.0035, "rad", "Kalman orientation measurement noise, > 0",
                                low=0.0, above=True, kernel="r_rot")  # fmt: skip
    # a walk of inf (or any larger than 1 m²/s) makes the static model follow every sample:
    # the estimator stops filtering without a word
    imm_static_walk: float = option(1e-9, "m²/s", "IMM: random walk of the static model, > 0",
                                    low=0.0, above=True, high=1.0, kernel="walk")  # fmt: skip
    imm_stay: float = option(0.99, "", "IMM: probability of staying in a mode per sample",
                             low=0.5, above=True, high=1.0, below=True, kernel="stay")  # fmt: skip
    kf_fuse_velocity: bool = option(
        False, "", "Kalman/IMM: fuse the suit's velocity channel where samples carry it",
        kernel="fuse_vel",
    )  # fmt: skip
    kf_meas_vel: float = option(0.01, "m/s", "Kalman/IMM: noise of the suit's velocity, > 0",
                                low=0.0, above=True, kernel="r_vel")  # fmt: skip
    kf_meas_angvel: float = option(
        0.002, "rad/s", "Kalman/IMM: noise of the suit's angular velocity, > 0",
        low=0.0, above=True, kernel="r_angvel",
    )  # fmt: skip
    kf_adaptive: bool = option(
        False, "", "Kalman/IMM: estimate the position/orientation noise online (kf_meas_* "
        "first), and the velocity channel's from its disagreement with the poses",
        kernel="adaptive",
    )  # fmt: skip
    posture_gain: float = option(1.0, "1/s", "HQP: gain of the posture level, >= 0", low=0.0)
    pink_position_cost: float = option(1.0, "1/m", "Pink FrameTask position cost, > 0",
                                       low=0.0, above=True)  # fmt: skip
    pink_orientation_cost: float = option(0.1, "1/rad", "Pink FrameTask orientation cost, >= 0",
                                          low=0.0)  # fmt: skip
    pink_posture_cost: float = option(1e-3, "1/rad", "Pink PostureTask cost, >= 0", low=0.0)
    pink_gain: float = option(1.0, "", "Pink FrameTask gain in (0, 1]: 1 closes the whole error "
                              "each step (Pink's default)", low=0.0, above=True,
                              high=1.0)  # fmt: skip
    pink_solver: str = option("daqp", "", "QP backend of Pink (a qpsolvers name)")
    home_refine: bool = option(
        False, "", "keep averaging the home pose while the user still stands still after homing",
        kernel="refine",
    )  # fmt: skip
    home_refine_tolerance: float = option(
        0.004, "m", "home refinement ends at a sample this far from the running mean, > 0",
        low=0.0, above=True, kernel="ref_tol",
    )  # fmt: skip
    home_refine_tolerance_deg: float = option(
        1.0, "deg", "... or turned this far from the running mean orientation, > 0",
        low=0.0, above=True, kernel="ref_rot", encode=lambda v, _c: math.radians(v),
    )  # fmt: skip
    acceleration_limits: bool = option(
        True, "", "limit joint accelerations (the arm's own, or max_acceleration); off: the paper"
    )
    max_acceleration: float = option(
        0.0, "rad/s²", "with acceleration_limits: this limit on every joint; 0: the arm's own",
        low=0.0,
    )  # fmt: skip
    max_torso_speed: float = option(
        3.0, "m/s", "plausibility envelope: samples implying a faster torso are rejected, > 0",
        low=0.0, above=True, kernel="max_speed",
    )  # fmt: skip
    max_torso_rate: float = option(
        10.0, "rad/s", "plausibility envelope: ... or a faster torso rotation, > 0",
        low=0.0, above=True, kernel="max_rate",
    )  # fmt: skip
    limit_hold: float = option(
        INPUT_TIMEOUT,
        "s",
        "position limits hold while a command stays in force this long (the watchdog "
        "timeout: a late sample), >= 0",
        low=0.0, kernel="limit_hold",
    )  # fmt: skip
    command_smoothing: float = option(
        0.0, "s", "time constant of the command's first-order shaping before the limits "
        "(0: off), >= 0",
        low=0.0, kernel="smooth_tau",
    )  # fmt: skip
    keep_clear: bool = option(
        False, "", "keep the links the joints move clear of the wearer (velocity dampers above "
        "the EE task; the standard body unless the front end gives one); every front end turns "
        "it on with its --clearance, default 0.08 m (--clearance 0: this value)",
        kernel="keep_clear",
    )  # fmt: skip
    body_interaction_distance: float = option(
        0.15, "m", "keep_clear: a link nearer the wearer than this may approach only slower "
        "and slower (d_i), > body_safety_distance",
        low=0.0, above=True, kernel="d_i",
    )  # fmt: skip
    body_safety_distance: float = option(
        0.05, "m", "keep_clear: a link nearer than this must move away (d_s), >= 0",
        low=0.0, kernel="d_s",
    )  # fmt: skip
    body_damper_speed: float = option(
        0.3, "m/s", "keep_clear: the approach speed allowed at body_interaction_distance (ξ), > 0",
        low=0.0, above=True, kernel="xi",
    )  # fmt: skip
    body_outrun_horizon: float = option(
        0.5, "s", "keep_clear: a measured body part closing in faster than the link could "
        "retreat is judged nearer by this long at the speed it gains, >= 0",
        low=0.0, kernel="outrun_t",
    )  # fmt: skip
    max_body_speed: float = option(
        10.0, "m/s", "keep_clear: a measured segment implying a faster move relative to T8 is "
        "rejected like a torso jump (body.plausible), > 0",
        low=0.0, above=True,
    )  # fmt: skip
    plausibility_horizon: float = option(
        0.1, "s", "envelope's longest time span; a rejection run this long requires re-homing",
        low=0.0, above=True, kernel="horizon",
    )  # fmt: skip
    max_clock_step: float = option(
        0.25, "s", "a sample whose time stamp advanced this much more than its arrival did is "
        "refused (the sender's clock stepped), > 0",
        low=0.0, above=True, kernel="clock_step",
    )  # fmt: skip
    singularity_threshold: float = option(
        0.02, "m/rad", "report NEAR_SINGULARITY below this smallest position singular value",
        low=0.0, kernel="singular",
    )  # fmt: skip

    def __post_init__(self) -> None:
        check_options(self)
        check_svf_shape(self.sigma0, self.nu)
        if not self.body_interaction_distance > self.body_safety_distance:
            raise ConfigError(
                f"body_interaction_distance ({self.body_interaction_distance:g} m) must exceed "
                f"body_safety_distance ({self.body_safety_distance:g} m)"
            )


"""The named methods every comparison, the live loop and the ROS node offer.

Methods (what every comparison shows):

* ``none`` — arm joints held: the EE rides on the body;
* ``nbm`` — the paper's nullspace-based method (no position feedback, as published);
* ``nbm_fb`` — NBM with the K_P Δp_E position feedback added (fair comparison with RJM);
* ``rjm`` — the paper's reconstructed-Jacobian method;
* ``nbm_fd``, ``rjm_fd`` — the same with the torso velocity from finite differences of the
  poses (what the first release gave them).

The paper's methods take the torso velocity v_H from the suit's velocity channel where the
samples carry it (estimator ``suit``), as the paper's system took it from the suit.
* ``oracle`` — the strict hierarchical QP with torso-rotation compensation, fed the true
  torso pose and velocity at the instant of actuation (no noise, no delay), same limits: the
  floor no causal controller can beat. (RJM fed the truth is not a floor under a tight speed
  limit: its per-joint clamp bends the EE velocity, which a QP with hard bounds avoids.)
* ``oracle_rts`` — the noisy-input floor: the same strict QP fed a Rauch–Tung–Striebel
  smoothing of the *same* noisy samples the causal methods get, over the whole take, without
  latency (:mod:`sracomp.evaluation.smoothing`): what "x× the floor" should compare with under
  noise, drift and jumps.

Beyond the paper (all with torso-rotation compensation, i.e. without assumption P1):

* ``ours_nopred`` — the bounded two-level least squares (EE position strictly before EE
  orientation, the joint bounds as constraints; ``solver = "bounded"``) on an IMM-filtered
  torso estimate (static / constant-acceleration Kalman filters), no prediction;
* ``ours`` — the same, predicting the torso past the sensor latency and over the control
  period (the feed-forward is the mean torso velocity while the command is held);
* ``hqp`` — strict hierarchical QP (position, orientation, posture) with hard joint limits on
  the same predicted estimate;
* ``pink`` — Pink's differential IK (the peer library) on the same predicted estimate.

A method is a set of :class:`~sracomp.compensation.controller.ControllerConfig` overrides; its
``solver`` is the config's ``solver`` (none, nbm, rjm, hqp, pink).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from sracomp.compensation.controller import ControllerConfig
from sracomp.errors import UnknownNameError

#: What a method is fed: the sensor's samples, the truth (oracle), or the RTS smoothing of
#: the sensor's samples over the whole take (the noisy-input floor).
SENSINGS = ("sensor", "truth", "smoothed")


@dataclass(frozen=True)
class MethodSpec:
    """A named method: controller overrides, and what it is fed (:data:`SENSINGS`).

    A method with ``predict`` in its overrides predicts past the latency of the conditions it
    runs under (the sensor's latency is known to the controller, as a datasheet value would be).
    """

    name: str
    description: str
    overrides: tuple[tuple[str, Any], ...]
    sensing: str = "sensor"

    @property
    def oracle(self) -> bool:
        """True if the method needs the whole take or the truth (it cannot run live)."""
        return self.sensing != "sensor"

    @property
    def predicts(self) -> bool:
        """True if the method predicts past the sensor latency."""
        return dict(self.overrides).get("predict", False)


# Our methods: torso rotation compensated, the IMM estimator (static / constant acceleration)
# fusing the suit's velocity channel where the samples carry it (trusted as far as it agrees
# with the poses), estimating the sensor's noise online (the configured 1 mm / 0.2° until it
# has seen ten samples) and fading its
# prediction where the innovations outgrow it (strong tracking: clean real data passes
# unfiltered), and a stiffer position feedback (K_P = 10 /s) than the paper-method default,
# softened to 2 /s at the steps where the torso moves faster than the joints' speed and
# position bounds let them follow and for 0.1 s after (``k_p_saturated``,
# ``k_p_saturated_hold``; benchmarks/experiments/saturation_rules.py). The home pose is
# refined while the wearer still stands still, until a sample leaves 5 σ of the measured
# noise (or the configured 4 mm / 1°): on a real take the wearer drifts while "still", and
# refining up to 4 mm lagged the true home by 2.2 mm on the dancer; on a noisy suit it halves
# the homing window's own error.
_OURS = (("rotation", True), ("estimator", "imm"), ("kf_fuse_velocity", True),
         ("kf_adaptive", True), ("home_refine", True), ("k_p", 10.0), ("k_p_saturated", 2.0),
         ("k_p_saturated_hold", 0.1))  # fmt: skip
_SUIT_V = (("estimator", "suit"),)
_FD = (("estimator", "fd"),)
_PREDICT = (("predict", True),)


METHOD_SPECS: dict[str, MethodSpec] = {
    m.name: m
    for m in (
        MethodSpec("none", "joints held; the EE rides on the body", (("solver", "none"),)),
        MethodSpec(
            "nbm",
            "paper's nullspace-based method (no position feedback), the suit's velocity",
            (("solver", "nbm"), ("position_feedback", False), *_SUIT_V),
        ),
        MethodSpec(
            "nbm_fb",
            "NBM with K_P Δp_E position feedback, the suit's velocity",
            (("solver", "nbm"), ("position_feedback", True), *_SUIT_V),
        ),
        MethodSpec(
            "nbm_fd",
            "paper's NBM, velocity by finite differences of the poses",
            (("solver", "nbm"), ("position_feedback", False), *_FD),
        ),
        MethodSpec(
            "rjm",
            "paper's reconstructed-Jacobian method (5×6 J_MR), the suit's velocity",
            (("solver", "rjm"), *_SUIT_V),
        ),
        MethodSpec(
            "rjm_fd",
            "paper's RJM, velocity by finite differences of the poses",
            (("solver", "rjm"), *_FD),
        ),
        MethodSpec(
            "oracle",
            "strict HQP with the true torso pose and velocity, no delay or noise",
            (("solver", "hqp"), ("estimator", "sample"), ("rotation", True)),
            sensing="truth",
        ),
        MethodSpec(
            "oracle_rts",
            "strict HQP on an RTS smoothing of the same noisy samples, no delay (noisy floor)",
            (("solver", "hqp"), ("estimator", "sample"), ("rotation", True)),
            sensing="smoothed",
        ),
        MethodSpec(
            "ours_nopred",
            "bounded least squares + rotation compensation on an IMM/Kalman estimate",
            (("solver", "bounded"), *_OURS),
        ),
        MethodSpec(
            "ours",
            "bounded least squares + rotation compensation + IMM/Kalman prediction",
            (("solver", "bounded"), *_OURS, *_PREDICT),
        ),
        MethodSpec(
            "hqp",
            "strict hierarchical QP, hard limits, IMM/Kalman prediction",
            (("solver", "hqp"), *_OURS, *_PREDICT),
        ),
        MethodSpec(
            "pink",
            "Pink differential IK (peer), IMM/Kalman prediction",
            (("solver", "pink"), *_OURS, *_PREDICT),
        ),
    )
}


def get_method(name: str) -> MethodSpec:
    """The method called ``name``."""
    if name not in METHOD_SPECS:
        raise UnknownNameError("method", name, list(METHOD_SPECS))
    return METHOD_SPECS[name]


def method_config(
    base: ControllerConfig,
    method: MethodSpec,
    *,
    dt: float,
    latency: float | None = None,
    pinned: frozenset[str] = frozenset(),
) -> ControllerConfig:
    """``base`` with the method's overrides, control period ``dt`` (s) and, for a predicting
    method, the ``latency`` (s) to predict past (None: keep the base's).

    A key in ``pinned`` — set by the user's config file — keeps the base's value over the
    method's default (e.g. ``k_p`` for ``ours``); the solver is always the method's.
    """
    changes: dict[str, Any] = {"dt": dt}
    if method.predicts and latency is not None:
        changes["latency"] = latency
    changes.update((k, v) for k, v in method.overrides if k == "solver" or k not in pinned)
    return dataclasses.replace(base, **changes)

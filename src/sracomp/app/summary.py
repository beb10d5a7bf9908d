"""What a live run did (:class:`LiveSummary`): counts, latencies, EE errors, the report a
run and the nodes print when they stop."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass
class LiveSummary:
    """What a live run did."""

    samples: int = 0
    commands: int = 0
    zero_commands: int = 0
    homings: int = 0
    stale_events: int = 0
    rejected: int = 0
    rehomes_required: int = 0  # rejection runs that lasted the plausibility horizon
    joint_faults: int = 0  # measured joints that did not follow the commands (stopped)
    stale_samples: int = 0  # samples that arrived older than the timeout (not followed)
    skipped: int = 0  # queued samples passed over for a newer one while running
    out_of_reach: int = 0  # running samples whose torso pose puts the home EE out of reach
    latencies: list[float] = field(default_factory=list)  # s, arrival → command written
    stale_reactions: list[float] = field(default_factory=list)  # s, last valid sample → zero
    # m, while running: the EE at the sample's torso pose and the joints at its arrival —
    # the simulated arm's, or with measured joints the arm's as read back and advanced by the
    # commands since (IntegratedArm.rebase, IntegratedArm.q_at)
    ee_errors: list[float] = field(default_factory=list)
    # m, the same from the joints exactly as read back (when they were advanced)
    read_back_errors: list[float] = field(default_factory=list)
    # with LiveLoop(log_steps=True), per running step: the loop clock (s) when handled and
    # when the sample arrived, the sample's stamp (s, the sender's clock) and its torso pose
    # (p m, q w, x, y, z; Σ_I) — to score the arm from a driver's own record of its joints
    # (benchmarks/integration/ros_live.py) — and the EE position held (m, Σ_I)
    step_log: list[list[float]] = field(default_factory=list)
    home_ee: list[float] | None = None
    none_errors: list[float] = field(default_factory=list)  # m, joints held at home instead
    messages: list[str] = field(default_factory=list)
    steps: int = 0  # controller steps answered while running
    first_step_at: float = math.nan  # loop clock (s) of the first and the last of them
    last_step_at: float = math.nan

    def report(self) -> dict[str, float | int | None]:
        """The figures a live benchmark compares (sracomp run, the ROS 1 and ROS 2 nodes print
        them as ``sracomp summary: {json}`` when they stop): controller steps per second while
        running, arrival → command latency p50 / p99 (ms, the loop's own clock), the EE error
        RMS (mm; simulated, or of the arm as read back) and with the joints held."""

        def ms(values: Sequence[float], pct: float) -> float | None:
            return round(1000 * float(np.percentile(values, pct)), 3) if values else None

        def ms_rms(values: Sequence[float]) -> float | None:
            return round(1000 * self._rms(values), 3) if values else None

        span = self.last_step_at - self.first_step_at
        return {
            "steps": self.steps,
            "steps_per_s": round((self.steps - 1) / span, 1) if span > 0 else None,
            "latency_p50_ms": ms(self.latencies, 50),
            "latency_p99_ms": ms(self.latencies, 99),
            "ee_rms_mm": ms_rms(self.ee_errors),
            "held_rms_mm": ms_rms(self.none_errors),
            "read_back_rms_mm": ms_rms(self.read_back_errors),
            "commands": self.commands,
            "homings": self.homings,
            "rejected": self.rejected,
        }

    @staticmethod
    def _rms(values: Sequence[float]) -> float:
        return math.sqrt(float(np.mean(np.square(values)))) if values else math.nan

    @property
    def rms_ee_error(self) -> float:
        """RMS EE position error of the simulated arm while running (m)."""
        return self._rms(self.ee_errors)

    @property
    def rms_none_error(self) -> float:
        """RMS EE error the arm would have with its joints held (m)."""
        return self._rms(self.none_errors)

"""What a live run did (:class:`LiveSummary`): counts, latencies, EE errors, the report a
run and the nodes print when they stop.

Hours cost what seconds do: every figure is kept in constant memory and updated in constant
time per step (:class:`Series`): an RMS as a running sum of squares, percentiles over the
newest :data:`WINDOW` values in a fixed ring. Only ``step_log`` (asked for by benchmarks
with ``log_steps``) keeps every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: Values a :class:`Series` keeps (at 240 Hz, the newest 4.5 min): percentiles are over them.
WINDOW = 65_536


class Series:
    """A series of a live run in constant memory: the RMS of every value (a running sum of
    squares), how many came, and the newest ``capacity`` values in a fixed ring (for
    percentiles and the status line)."""

    def __init__(self, capacity: int = WINDOW) -> None:
        self._data = np.zeros(capacity)
        self.count = 0
        self._sum_sq = 0.0

    def append(self, value: float) -> None:
        """Add one value (the oldest kept is forgotten when the ring is full)."""
        self._data[self.count % self._data.size] = value
        self.count += 1
        self._sum_sq += value * value

    def __len__(self) -> int:
        return self.count

    def __bool__(self) -> bool:
        return self.count > 0

    def newest(self, k: int | None = None) -> np.ndarray:
        """The newest ``k`` values kept (every one kept: None), oldest first (a copy)."""
        kept = min(self.count, self._data.size)
        n = kept if k is None else min(k, kept)
        return self._data[(self.count - n + np.arange(n)) % self._data.size]

    @property
    def last(self) -> float:
        """The newest value (NaN before any)."""
        return float(self._data[(self.count - 1) % self._data.size]) if self.count else math.nan

    @property
    def rms(self) -> float:
        """The RMS of every value so far (NaN before any)."""
        return math.sqrt(self._sum_sq / self.count) if self.count else math.nan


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
    returns: int = 0  # returns to the working posture before a re-home
    stale_samples: int = 0  # samples that arrived older than the timeout (not followed)
    skipped: int = 0  # queued samples passed over for a newer one while running
    out_of_reach: int = 0  # running samples whose torso pose puts the home EE out of reach
    latencies: Series = field(default_factory=Series)  # s, arrival → command written
    stale_reactions: Series = field(default_factory=lambda: Series(1024))  # s, last valid → zero
    # m, while running: the EE at the sample's torso pose and the joints at its arrival —
    # the simulated arm's, or with measured joints the arm's as read back and advanced by the
    # commands since (IntegratedArm.rebase, IntegratedArm.q_at)
    ee_errors: Series = field(default_factory=Series)
    # m, the same from the joints exactly as read back (when they were advanced)
    read_back_errors: Series = field(default_factory=Series)
    # with LiveLoop(log_steps=True), per running step: the loop clock (s) when handled and
    # when the sample arrived, the sample's stamp (s, the sender's clock) and its torso pose
    # (p m, q w, x, y, z; Σ_I) — to score the arm from a driver's own record of its joints
    # (benchmarks/integration/ros_live.py) — and the EE position held (m, Σ_I)
    step_log: list[list[float]] = field(default_factory=list)
    home_ee: list[float] | None = None
    none_errors: Series = field(default_factory=Series)  # m, joints held at home instead
    messages: list[str] = field(default_factory=list)
    # keep_clear: the smallest distance (m) of a moved link from the wearer while running,
    # and the link and body capsule (names, "link ~ body")
    min_clearance: float = math.inf
    min_clearance_pair: str = ""
    steps: int = 0  # controller steps answered while running
    first_step_at: float = math.nan  # loop clock (s) of the first and the last of them
    last_step_at: float = math.nan

    def report(self) -> dict[str, float | int | None]:
        """The figures a live benchmark compares (sracomp run, the ROS 1 and ROS 2 nodes print
        them as ``sracomp summary: {json}`` when they stop): controller steps per second while
        running, arrival → command latency p50 / p99 (ms, the loop's own clock), the EE error
        RMS (mm; simulated, or of the arm as read back) and with the joints held."""

        latencies = self.latencies.newest()

        def ms(pct: float) -> float | None:
            return round(1000 * float(np.percentile(latencies, pct)), 3) if latencies.size else None

        def ms_rms(values: Series) -> float | None:
            return round(1000 * values.rms, 3) if values else None

        span = self.last_step_at - self.first_step_at
        return {
            "steps": self.steps,
            "steps_per_s": round((self.steps - 1) / span, 1) if span > 0 else None,
            "latency_p50_ms": ms(50),
            "latency_p99_ms": ms(99),
            "ee_rms_mm": ms_rms(self.ee_errors),
            "held_rms_mm": ms_rms(self.none_errors),
            "read_back_rms_mm": ms_rms(self.read_back_errors),
            "commands": self.commands,
            "homings": self.homings,
            "rejected": self.rejected,
            "min_clearance_mm": (
                round(1000 * self.min_clearance, 1) if math.isfinite(self.min_clearance) else None
            ),
            "min_clearance_pair": self.min_clearance_pair or None,
        }

    @property
    def rms_ee_error(self) -> float:
        """RMS EE position error of the simulated arm while running (m)."""
        return self.ee_errors.rms

    @property
    def rms_none_error(self) -> float:
        """RMS EE error the arm would have with its joints held (m)."""
        return self.none_errors.rms

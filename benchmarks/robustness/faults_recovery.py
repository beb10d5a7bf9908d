"""Round-three fault classes of ``benchmarks/robustness/faults.py`` that run in this process
(issue 35): the rejoin after a gap, the sway after a re-home, and the sender's clock. Each
returns ``{"tried", "mishandled", "rows"}``.

The live loop runs on a scripted clock (:class:`~benchmarks.robustness.faults_inputs.Scripted`,
or a source whose stamps run off its clock here), so what is measured is the rule, not this
machine's scheduling.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from benchmarks.robustness.faults_inputs import DT, Scripted, _loop
from sracomp.app.setup import Setup
from sracomp.errors import ConfigError
from sracomp.evaluation.faults import yaw_quat
from sracomp.motion.trajectory import TorsoSample

#: Rejoin: the peak after a gap may be at most this times the peak before it.
REJOIN_RATIO = 1.2
#: Re-home: the sway after it may drive no joint faster (rad/s, Gen3 lite).
REHOME_SPEED = 1.0
NAN3 = np.full(3, np.nan)


def _sway(t: float, amp: float = 0.05, hz: float = 0.5) -> np.ndarray:
    """Still until 1.5 s, then a sideways sway (m)."""
    return np.array([0.0, amp * math.sin(2 * math.pi * hz * max(t - 1.5, 0.0)), 1.3])


def _peak(sink, t0: float, t1: float) -> float:
    """The largest |θ̇_i| (rad/s) of the commands sent in [t0, t1)."""
    return max((float(np.max(np.abs(c.qdot))) for c, t in zip(sink.commands, sink.times,
                strict=True) if t0 <= t < t1), default=0.0)  # fmt: skip


def run_rejoin(setup: Setup, methods: tuple[str, ...]) -> dict:
    """A 5 cm, 0.5 Hz sway with a gap in the input — NaN samples for 1 s (the issue: 0.90
    rad/s after it, 0.37 before, the EE pulled 47 mm in 0.5 s) or no samples for 1 s — from
    4 s on: handled when the commands of the 2 s after the gap (the rejoin, before its cap
    may rise) peak at most 1.2× the peak of the 1 s before it, and the loop never re-homed."""
    rows = []
    for method in methods:
        for case in ("NaN samples 1 s", "no samples 1 s"):

            def motion(t: float, case: str = case) -> TorsoSample:
                if case.startswith("NaN") and 4.0 <= t < 5.0:
                    return TorsoSample(t, NAN3.copy(), yaw_quat(0.0))
                return TorsoSample(t, _sway(t), yaw_quat(0.0))

            src = Scripted(motion, 8.0)
            if case.startswith("no"):
                src = _Gap(src, 4.0, 5.0)
            loop, sink = _loop(setup, method, src)
            loop.run(duration=8.0)
            before, after = _peak(sink, 3.0, 4.0), _peak(sink, 5.0, 7.0)
            ok = after <= REJOIN_RATIO * before + 1e-9 and loop.summary.homings == 1
            rows.append({"method": method, "case": case, "peak_before_rad_s": before,
                         "peak_after_rad_s": after, "homings": loop.summary.homings,
                         "handled": ok})  # fmt: skip
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows), "rows": rows}


class _Gap:
    """A scripted source with no samples in [t0, t1) (they never arrive)."""

    def __init__(self, src: Scripted, t0: float, t1: float) -> None:
        self.src, self.t0, self.t1 = src, t0, t1

    @property
    def last_arrival(self) -> float:
        return self.src.last_arrival

    @property
    def now(self) -> float:
        return self.src.now

    @now.setter
    def now(self, value: float) -> None:
        self.src.now = value

    def clock(self) -> float:
        return self.src.clock()

    def poll(self, timeout: float) -> TorsoSample | None:
        sample = self.src.poll(timeout)
        if sample is not None and self.t0 <= sample.t < self.t1:
            return None
        return sample


def _walk_then_sway(t: float, walk: np.ndarray) -> TorsoSample:
    """Still 1.5 s; moves by ``walk`` (m) over 1.5 s and stays (the arm compensates to a
    posture far from the working one); input lost 3.5–6 s; still again, then from 16 s a
    5 cm, 0.5 Hz sway (the return to the working posture has 10 s)."""
    s = min(max(t - 1.5, 0.0) / 1.5, 1.0)
    p = np.array([0.0, 0.0, 1.3]) + (3 * s**2 - 2 * s**3) * walk
    p[1] += 0.05 * math.sin(2 * math.pi * 0.5 * max(t - 16.0, 0.0))
    return TorsoSample(t, p, yaw_quat(0.0))


#: Where the wearer goes before the input is lost (m): steps that leave the Gen3 lite near a
#: joint limit or with a low σ_min if it re-homed there.
WALKS = {"30 cm forward": (0.3, 0.0, 0.0), "20 cm back": (-0.2, 0.0, 0.0),
         "25 cm left": (0.0, 0.25, 0.0), "25 cm right": (0.0, -0.25, 0.0),
         "25 cm down": (0.0, 0.0, -0.25), "20 cm up": (0.0, 0.0, 0.2)}  # fmt: skip


def _quality(setup: Setup, q: np.ndarray) -> tuple[float, float]:
    """The joint margin (rad) and σ_min(J_v) (m/rad) at ``q``, computed here from the limits
    and the Jacobian (not the controller's own check)."""
    lim = setup.arm.limits
    margin = float(np.min(np.minimum(q - lim.lower, lim.upper - q)))
    return margin, float(np.linalg.svd(setup.arm.jacobian(q)[:3], compute_uv=False)[-1])


def run_rehome(setup: Setup, methods: tuple[str, ...]) -> dict:
    """The wearer moves (:data:`WALKS`), the input is lost for 2.5 s (the loop re-homes), the
    wearer stands still and then sways: handled when the sway after the re-home drives no
    joint faster than 1.0 rad/s (the issue: 1.6 rad/s, joint 2 at −2.74 of −2.76, σ_min
    0.026). Reported: the loop's return to the working posture, the joint margin and σ_min at
    the re-home, and the method's peak on the same sway at the working posture with no fault
    (what the method itself needs there)."""
    rows = []
    for method in methods:
        # the same sway at the working posture with no fault at all: what the method itself
        # needs, beside which the re-home's figure is read
        src = Scripted(lambda t: _walk_then_sway(t, np.zeros(3)), 20.0)
        loop, sink = _loop(setup, method, src)
        loop.run(duration=20.0)
        unfaulted = _peak(sink, 16.0, 20.0)
        for case, walk in WALKS.items():
            w = np.array(walk)
            src = _Gap(Scripted(lambda t, w=w: _walk_then_sway(t, w), 20.0), 3.5, 6.0)
            loop, sink = _loop(setup, method, src)
            loop.run(duration=20.0)
            homed = [t for t, c in zip(sink.times, sink.commands, strict=True)
                     if c.status == "HOMED"]  # fmt: skip
            k = [i for i, c in enumerate(sink.commands) if c.status == "HOMED"]
            margin, sigma = _quality(setup, sink.commands[k[1]].q) if len(k) > 1 else (
                math.nan, math.nan)
            peak = _peak(sink, homed[1], 20.0) if len(homed) > 1 else math.nan
            ok = len(homed) == 2 and peak <= REHOME_SPEED + 1e-9
            rows.append({"method": method, "case": case, "rehomed_at_s": homed[1:2],
                         "returns": getattr(loop.summary, "returns", 0),
                         "margin_at_rehome_rad": margin, "sigma_at_rehome": sigma,
                         "peak_after_rehome_rad_s": peak,
                         "peak_same_sway_no_fault_rad_s": unfaulted, "handled": ok})  # fmt: skip
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows), "rows": rows}


class _Clock:
    """A still wearer whose sender's stamps run ``ratio`` × the loop's clock, one sample per
    period of the loop; or, ``pairs``, each stamp sent twice (two poses) — or with a clock step
    of 5 s at 3 s."""

    def __init__(self, ratio: float = 1.0, pairs: bool = False, step: float = 0.0) -> None:
        self.now, self.k, self.last_arrival = 0.0, 0, math.nan
        self.ratio, self.pairs, self.step = ratio, pairs, step

    def clock(self) -> float:
        return self.now

    def poll(self, timeout: float) -> TorsoSample | None:
        due = self.k * DT
        if due > self.now + timeout:
            self.now += timeout
            return None
        self.now = max(self.now, due)
        self.last_arrival, self.k = due, self.k + 1
        t = (self.k // 2 * 2 if self.pairs else self.k) * DT * self.ratio
        t += self.step if due >= 3.0 else 0.0
        p = _sway(due, 0.02) if self.pairs else np.array([0.0, 0.0, 1.3])
        return TorsoSample(t, p, yaw_quat(0.0))


def run_clock(setup: Setup) -> dict:
    """The sender's clock: 2× and 10× fast (the issue: homed after 0.5 s and 0.1 s of real
    stillness) and 2× slow — handled when the loop never homes before 1 s of arrivals and
    refuses the clock in one line; equal stamp pairs while swaying — each refusal named "the
    same time stamp"; a 5 s clock step — named "the sender's clock stepped", never followed."""
    rows = []
    for ratio in (2.0, 10.0, 0.5):
        src = _Clock(ratio)
        loop, sink = _loop(setup, "ours", src)
        error = ""
        try:
            loop.run(duration=4.0)
        except ConfigError as exc:
            error = str(exc)
        homed = [t for t, c in zip(sink.times, sink.commands, strict=True) if c.status == "HOMED"]
        ok = not homed and "clock" in error and "\n" not in error
        rows.append({"case": f"clock {ratio:g}x", "homed_at_s": homed[:1], "error": error,
                     "handled": ok})  # fmt: skip
    for case, make in (("equal stamp pairs", lambda: _Clock(pairs=True)),
                       ("clock step 5 s", lambda: _Clock(step=5.0))):  # fmt: skip
        src = make()
        loop, sink = _loop(setup, "ours", src)
        loop.run(duration=4.0)
        words = "the same time stamp" if "pairs" in case else "the sender's clock stepped"
        named = [m for m in loop.summary.messages if words in m]
        moved_after = _peak(sink, 3.0 + 2 * DT, 3.5) if "step" in case else 0.0
        ok = bool(named) and moved_after == 0.0 and loop.summary.rejected > 0
        rows.append({"case": case, "rejected": loop.summary.rejected, "named": named[:1],
                     "handled": ok})  # fmt: skip
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows), "rows": rows}


CASES: dict[str, Callable[..., dict]] = {"rejoin": run_rejoin, "re-home": run_rehome}

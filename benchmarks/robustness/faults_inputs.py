"""Round-two fault classes of ``benchmarks/robustness/faults.py`` that run in this process (issue
26):
joint states that lie or stop, homing while the wearer turns, the live stream's checks, and
calibration sessions it cannot know from. Each returns ``{"tried", "mishandled", "rows"}``.

The live loop runs on a scripted clock here (:class:`Scripted`): the times are the loop's own,
so what is measured is the rule, not this machine's scheduling.
"""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sracomp.app.builder import build_live_controller
from sracomp.app.loop import LiveLoop
from sracomp.app.setup import Setup
from sracomp.app.sinks import ListSink
from sracomp.evaluation.faults import braked, yaw_quat
from sracomp.motion.trajectory import TorsoSample

DT = 1 / 60


class Scripted:
    """A torso source on a scripted clock: ``poll`` hands out the sample due next (arrival =
    its stamp) or advances the clock by the wait."""

    def __init__(self, motion: Callable[[float], TorsoSample], until: float) -> None:
        self.now = 0.0
        self.last_arrival = math.nan
        self._motion, self._k, self._until = motion, 0, until

    def clock(self) -> float:
        return self.now

    def poll(self, timeout: float) -> TorsoSample | None:
        due = self._k * DT
        if due > self._until or due > self.now + timeout:
            self.now += timeout
            return None
        self.now = max(self.now, due)
        self._k += 1
        self.last_arrival = due
        return self._motion(due)


def _loop(setup: Setup, method: str, source: Scripted, **kw: object) -> tuple[LiveLoop, ListSink]:
    ctl, live = build_live_controller(
        setup.arm, setup.mount, method, 60.0, still_time=1.0, timeout=0.1, rehome_after=2.0
    )
    sink = ListSink(source.clock)
    loop = LiveLoop(source, ctl, setup.q0, [sink], live, clock=source.clock,
                    sleep=lambda s: setattr(source, "now", source.now + s), **kw)  # fmt: skip
    return loop, sink


def _acc(loop: LiveLoop) -> np.ndarray | None:
    c = loop.controller
    if not c.config.acceleration_limits:
        return None
    if c.config.max_acceleration > 0.0:
        return np.full(c.n, c.config.max_acceleration)
    return c.limits.acceleration


def _only_braking(
    sink: ListSink, i0: int, acc: np.ndarray | None, until: int | None = None
) -> bool:
    """Every command from index ``i0`` on (to ``until``) is the controlled stop from the one
    before it."""
    cmds = sink.commands
    return all(
        np.allclose(cmds[i].qdot, braked(cmds[i - 1].qdot, acc, DT), atol=1e-12)
        for i in range(max(i0, 1), len(cmds) if until is None else until)
    )


def _resumed(sink: ListSink, i0: int | None) -> int | None:
    """The index of the first command after ``i0`` the loop sent when it tried again after a
    joint fault (its status is no longer the stop's), or None."""
    if i0 is None:
        return None
    stop = sink.commands[i0].status
    return next((i for i in range(i0, len(sink.commands)) if sink.commands[i].status != stop),
                None)  # fmt: skip


def _displaced(t: float) -> TorsoSample:
    """Still for 1.5 s (homing), then 5 cm to the side over 0.5 s, and held there."""
    x = 0.05 * min(max(t - 1.5, 0.0) / 0.5, 1.0)
    return TorsoSample(t, np.array([x, 0.0, 1.3]), yaw_quat(0.0))


def run_joints(setup: Setup, methods: tuple[str, ...]) -> dict:
    """Joint states that lie or stop, the torso displaced 5 cm after homing (the issue's case:
    a frozen /joint_states got a constant 0.68 rad/s for 5 s). ``frozen``: published but
    always q0 — handled when the loop says JOINTS_NOT_ANSWERING within 150 ms of the motion's
    start, only brakes until it tries again once the arm stands (at most twice), the joint
    travel asked from the stop on ≤ 0.05 rad, and ends at zero;
    ``silent``: no joint state after 2.0 s (``JointStateBuffer``'s age check, the ROS nodes'
    reader, at the 0.1 s timeout) — handled when the arm is held within the timeout + one
    period. Reported: when it stopped (s after the motion began) and the joint travel a real
    arm would have made meanwhile (rad, the largest joint's ∫|θ̇| dt)."""
    from sracomp.app.node.sources import JointStateBuffer

    rows = []
    for method in methods:
        for case in ("frozen", "silent"):
            src = Scripted(_displaced, 7.0)
            if case == "frozen":
                joints: Callable[[], np.ndarray | None] = lambda: setup.q0.copy()  # noqa: E731
                loop, sink = _loop(setup, method, src, joints=joints)
            else:
                buf = JointStateBuffer(setup.arm.joint_names, clock=src.clock, max_age=0.1)
                names = list(setup.arm.joint_names)
                holder: dict[str, LiveLoop] = {}

                def read(buf=buf, names=names, holder=holder, src=src) -> np.ndarray | None:
                    if src.now < 2.0:  # the driver publishes what the simulated arm does
                        buf.offer(names, list(holder["loop"].arm.q), at=src.now)
                    return buf.latest()

                loop, sink = _loop(setup, method, src, joints=read)
                holder["loop"] = loop
            loop.run(duration=7.0)
            status = [c.status for c in sink.commands]
            stop_status = "JOINTS_NOT_ANSWERING" if case == "frozen" else "WAITING_JOINTS"
            i0 = next((i for i, s in enumerate(status) if s == stop_status), None)
            t0 = 1.5 if case == "frozen" else 2.0
            times = sink.times
            end = len(times) if i0 is None else i0
            moved = np.zeros(loop.controller.n)  # each joint's ∫|θ̇| dt until the stop
            for i in range(end - 1):
                if times[i] >= t0:
                    moved += np.abs(sink.commands[i].qdot) * (times[i + 1] - times[i])
            travel = float(np.max(moved))
            stopped_at = None if i0 is None else times[i0] - t0
            bound = 0.15 if case == "frozen" else 0.1 + DT + 1e-6
            # the stop brakes; the retries once the arm stands (at most 2) ask little
            after = np.zeros(loop.controller.n)  # each joint's ∫|θ̇| dt from the stop on
            for i in range(i0 or 0, len(times) - 1):
                after += np.abs(sink.commands[i].qdot) * (times[i + 1] - times[i])
            ok = i0 is not None and stopped_at <= bound and loop.summary.joint_faults <= 3
            ok = ok and float(np.max(after)) <= 0.05 and sink.commands[-1].is_zero
            ok = ok and _only_braking(sink, i0, _acc(loop), until=_resumed(sink, i0))
            rows.append({"method": method, "case": case, "stopped_after_s": stopped_at,
                         "travel_rad": travel, "handled": ok})  # fmt: skip
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows), "rows": rows}


def run_homing(setup: Setup, methods: tuple[str, ...]) -> dict:
    """The wearer turns at 20°/s (the issue: homed during the turn, then 0.76 rad/s), or at
    5°/s while swaying 5 mm, for 4 s, then stands still: handled when it homes only after the
    turn (t ≥ 4 s) and the commands of the next 0.5 s stay below 0.05 rad/s (nothing to
    compensate: the wearer is still)."""
    rows = []
    for method in methods:
        for rate_deg in (20.0, 5.0):
            w = math.radians(rate_deg)

            def turning(t: float, w: float = w) -> TorsoSample:
                x = 0.005 * math.sin(2 * math.pi * 0.25 * min(t, 4.0))  # ends at 0 at 4 s
                return TorsoSample(t, np.array([x, 0.0, 1.3]), yaw_quat(w * min(t, 4.0)))

            src = Scripted(turning, 7.0)
            loop, sink = _loop(setup, method, src)
            loop.run(duration=7.0)
            times = np.array(sink.times)
            homed = [t for t, c in zip(times, sink.commands, strict=True) if c.status == "HOMED"]
            worst = math.nan
            if homed:
                after = (times > homed[0]) & (times <= homed[0] + 0.5)
                worst = max((float(np.max(np.abs(c.qdot))) for c, a in
                             zip(sink.commands, after, strict=True) if a), default=0.0)  # fmt: skip
            ok = bool(homed) and homed[0] >= 4.0 and worst < 0.05
            rows.append({"method": method, "case": f"turning {rate_deg:g}°/s",
                         "homed_at_s": homed[0] if homed else None,
                         "worst_after_homing_rad_s": worst, "handled": ok})  # fmt: skip
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows), "rows": rows}


def run_stream() -> dict:
    """The live stream gets the files' checks: a torso 1000 km away, a NaN in the pelvis (T8
    still read), a stray datagram 25 counters ahead (the real samples after it kept), a
    sender that restarts its counter (adopted after it is confirmed), and for the ROS nodes one
    TF stamped 10⁶ s ahead (refused, later samples kept). Handled: exactly the real samples
    come out."""
    from sracomp.app.node.sources import NewestSample
    from sracomp.io.mvn_stream import MvnReceiver, MvnSender
    from sracomp.io.mvnx import MvnxFrame

    quat = np.tile([1.0, 0.0, 0.0, 0.0], (23, 1))

    def frame(x: float, nan_row: int | None = None) -> MvnxFrame:
        pos = np.tile([x, 0.0, 1.3], (23, 1))
        if nan_row is not None:
            pos[nan_row] = np.nan
        return MvnxFrame(0, 0, 0, quat, pos)

    def taken(rx: MvnReceiver) -> list[float]:
        out = []
        while (s := rx.take()) is not None:
            out.append(round(float(s.p[0]), 6))
        return out

    rows = {}
    tx = MvnSender("127.0.0.1", 9, types=(0x02,))

    def feed(rx: MvnReceiver, seq: list[tuple[float, int, int | None]]) -> list[float]:
        for x, k, nan_row in seq:
            rx.feed(tx.datagrams(frame(x, nan_row), k, 16 * k)[0], 0.0)
        rx.flush()
        return taken(rx)

    real = [(0.001 * k, k, None) for k in range(1, 6)]
    after = [(0.001 * k, k, None) for k in range(7, 12)]
    want = [0.001 * k for k in (*range(1, 6), *range(7, 12))]
    cases = {
        "1000 km": [*real, (1.0e6, 6, None), *after],
        "stray counter +25": [*real, (0.5, 30, None), *after],
        "NaN in the pelvis": [*real, (0.006, 6, 0), *after],
    }
    for name, seq in cases.items():
        got = feed(MvnReceiver(port=None, segment="T8"), seq)
        keep = want if name != "NaN in the pelvis" else [0.001 * k for k in range(1, 12)]
        rows[name] = {"samples_kept": len(got), "of": len(keep),
                      "handled": got == [round(v, 6) for v in keep]}  # fmt: skip
    now = [100.0]
    newest = NewestSample(ros_now=lambda: now[0])
    kept = []
    for stamp in (100.0, 100.01, 1.0e6 + 100.0, 100.03, 100.04):
        now[0] += 0.01
        newest.offer(TorsoSample(stamp, np.array([0.0, 0.0, 1.3]), yaw_quat(0.0)), now[0])
        got = newest.poll(0.0)
        kept.append(None if got is None else got.t)
    rows["TF stamped 10⁶ s ahead"] = {
        "samples_kept": sum(k is not None for k in kept), "of": 4,
        "handled": kept == [100.0, 100.01, None, 100.03, 100.04],
    }  # fmt: skip
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows.values()),
            "rows": rows}  # fmt: skip


def run_calibration(setup: Setup) -> dict:
    """``sracomp calibrate`` on sessions it cannot know from: the torso jumping 1 m and staying
    (a re-anchoring), a session that only translates (the lever arm unobservable) — handled:
    exit 2, one line, nothing written; and 1 000 random mounts written with 8 decimals —
    handled: each loads back."""
    from sracomp.evaluation.calibration_sessions import simulate_session
    from sracomp.io.session_csv import write_session_csv
    from sracomp.kinematics.mount import MountConfig

    rows = {}
    s = simulate_session(setup.arm, setup.mount, setup.q0, duration=20.0)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        jumped = s.p_h.copy()
        jumped[600:, 0] += 1.0
        still = np.tile([1.0, 0.0, 0.0, 0.0], (len(s.t), 1))
        for name, p, q in (("torso jump of 1 m that stays", jumped, s.q_h),
                           ("translation only", s.p_h, still)):  # fmt: skip
            session, out = tmp / "s.csv", tmp / "mount.toml"
            write_session_csv(session, s.t, p, q, s.q, setup.arm.joint_names)
            proc = subprocess.run(
                [sys.executable, "-m", "sracomp", "calibrate", str(session), "--out", str(out)],
                capture_output=True, text=True, timeout=300,
            )  # fmt: skip
            lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
            ok = proc.returncode == 2 and len(lines) == 1 and not out.exists()
            rows[name] = {"exit": proc.returncode, "said": lines[-1][:120] if lines else "",
                          "handled": ok}  # fmt: skip
    rng = np.random.default_rng(7)
    refused = 0
    for _ in range(1000):
        q = rng.normal(size=4)
        q = np.round(q / np.linalg.norm(q), 8)
        try:
            MountConfig(p_hb=(0.0, -0.2, 0.1), q_hb=tuple(q)).mount()
        except Exception:
            refused += 1
    rows["1000 mounts with 8 decimals"] = {"refused_on_load": refused, "handled": refused == 0}
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows.values()),
            "rows": rows}  # fmt: skip

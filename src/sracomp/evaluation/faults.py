"""Fault injection: drive the controller and the MVN receiver with bad input and count what
they did with it (used by the fuzz tests and ``benchmarks/robustness/faults.py``).

:func:`fuzz_controller` feeds a controller a plausible random torso walk — its ground truth —
with faults injected at random: non-finite values, 1–3 m position jumps, heading flips of
120–180°, suit velocities of 10 m/s to 10⁶ m/s, time stamps that stand still or go back,
non-unit quaternions, joint vectors that are NaN or outside the limits, arrival jitter and
arrivals that do not advance. Every command
is checked against the limits the controller was given (speed; position after one period
from a joint vector inside the limits; acceleration when limited) and, for each injected jump
or flip — implausible against any accepted sample, since those lie on the walk — against
zero. :func:`fuzz_receiver` feeds the receiver valid MVN datagrams of which a fraction are
mutated (bits flipped, truncated, extended, header bytes and float values overwritten, random
bodies) and checks every sample it hands out.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from sracomp.compensation.controller import CompensationController, StepStatus
from sracomp.io.mvn_stream import MvnReceiver, MvnSender
from sracomp.io.mvnx import MvnxFrame
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import FloatArray


def yaw_quat(angle: float) -> FloatArray:
    """Unit quaternion (w, x, y, z) of a rotation by ``angle`` rad about z."""
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


@dataclass
class ControllerFuzz:
    """What :func:`fuzz_controller` saw: steps run, faults injected by kind, and the counts of
    commands that broke a rule (all must be 0), with the largest command (rad/s) on a step
    that carried an implausible sample."""

    steps: int = 0
    injected: int = 0  # implausible jumps, flips and velocities
    other_faults: int = 0  # NaN/inf, non-unit quaternions, time, joints, arrival
    rehomings: int = 0  # REHOME_REQUIRED latched (then re-homed on the walk)
    followed: int = 0  # non-zero commands on an implausible sample
    nonfinite: int = 0
    speed_violations: int = 0
    position_violations: int = 0
    acceleration_violations: int = 0
    worst_after_implausible: float = 0.0

    @property
    def violations(self) -> int:
        """Every broken rule."""
        return (
            self.followed
            + self.nonfinite
            + self.speed_violations
            + self.position_violations
            + self.acceleration_violations
        )


def fuzz_controller(
    controller: CompensationController,
    q0: FloatArray,
    steps: int,
    rng: np.random.Generator,
    *,
    accel_limit: FloatArray | None = None,
    dt: float = 1 / 60,
) -> ControllerFuzz:
    """Run ``steps`` fuzzed steps (see the module docstring) from joints ``q0`` (rad)."""
    c, lim, report = controller, controller.limits, ControllerFuzz()
    p, yaw, t, arrival = np.array([0.0, 0.0, 1.3]), 0.0, 0.0, 0.0
    c.reset(TorsoSample(t, p.copy(), yaw_quat(yaw)), q0, arrival)
    q = np.array(q0, dtype=np.float64)
    prev = np.zeros(c.n)
    for _ in range(steps):
        # the true walk: ≤ 1.5 cm and ≤ 2.3° per step, inside the 3 m/s, 10 rad/s envelope
        p = 0.9999 * p + 0.0001 * np.array([0.0, 0.0, 1.3]) + rng.uniform(-0.005, 0.005, 3)
        yaw += rng.uniform(-0.04, 0.04)
        t += dt
        arrival += dt * rng.uniform(0.5, 1.5)
        sp, sq, st, sa, sqj = p.copy(), yaw_quat(yaw), t, arrival, q.copy()
        implausible = False
        fault = rng.random()
        if fault < 0.02:
            sp = sp + rng.choice([-1.0, 1.0], 3) * rng.uniform(1.0, 3.0, 3)
            implausible = True
        elif fault < 0.04:
            sq = yaw_quat(yaw + rng.choice([-1.0, 1.0]) * rng.uniform(2.1, math.pi))
            implausible = True
        elif fault < 0.05:
            sp[rng.integers(3)] = rng.choice([np.nan, np.inf, -np.inf])
        elif fault < 0.06:
            sq = sq * rng.choice([2.0, 1e-6, 0.9])
        elif fault < 0.07:
            st = t - dt * float(rng.integers(1, 3))  # time stands still or goes back
        elif fault < 0.08:
            sqj[rng.integers(c.n)] = rng.choice([np.nan, 10.0, -10.0])
        elif fault < 0.085:
            sa = arrival - 0.5  # arrival does not advance
        elif fault < 0.095:  # the suit's velocity channel far beyond a torso's
            sv = rng.normal(0.0, 1.0, 3) * rng.choice([10.0, 1e3, 1e6])
            implausible = bool(np.linalg.norm(sv) > 3.0)
        report.other_faults += (not implausible) and fault < 0.085
        cmd = c.step(TorsoSample(st, sp, sq, sv if 0.085 <= fault < 0.095 else None), sqj,
                     sa).copy()  # fmt: skip
        report.steps += 1
        report.nonfinite += not np.all(np.isfinite(cmd))
        report.speed_violations += bool(np.any(np.abs(cmd) > lim.velocity + 1e-9))
        if np.all(np.isfinite(sqj)) and np.all((sqj >= lim.lower) & (sqj <= lim.upper)):
            nxt = sqj + cmd * dt
            report.position_violations += not np.all(
                (nxt >= lim.lower - 1e-9) & (nxt <= lim.upper + 1e-9)
            )
        joints_ok = bool(np.all(np.isfinite(sqj)))
        joints_ok = joints_ok and bool(np.all((sqj >= lim.lower) & (sqj <= lim.upper)))
        if accel_limit is not None and joints_ok:  # a joint found outside is stopped at once
            report.acceleration_violations += _over(cmd, prev, accel_limit, dt)
        if implausible:
            # never followed: the command is the controlled stop from the one in force
            report.injected += 1
            report.followed += not np.allclose(cmd, braked(prev, accel_limit, dt), atol=1e-12)
            report.worst_after_implausible = max(
                report.worst_after_implausible, float(np.max(np.abs(cmd)))
            )
        q = np.clip(q + cmd * dt, lim.lower, lim.upper)
        prev = cmd
        if c.status & StepStatus.REHOME_REQUIRED:  # as the live loop: stop, then re-home
            report.rehomings += 1
            while np.any(prev != 0.0):
                cmd = c.brake().copy()
                if accel_limit is not None:
                    report.acceleration_violations += _over(cmd, prev, accel_limit, dt)
                q = np.clip(q + cmd * dt, lim.lower, lim.upper)
                prev = cmd
            c.reset(TorsoSample(t, p.copy(), yaw_quat(yaw)), q, arrival)
    return report


def braked(prev: FloatArray, accel: FloatArray | None, dt: float) -> FloatArray:
    """The controlled stop's next command (rad/s) from the command in force ``prev``, each
    joint brought towards zero by at most ``accel`` × ``dt`` (rad/s², s; None: zero at once) —
    written out independently of the kernel."""
    if accel is None:
        return np.zeros_like(prev)
    return np.sign(prev) * np.maximum(np.abs(prev) - accel * dt, 0.0)


def _over(cmd: FloatArray, prev: FloatArray, accel: FloatArray, dt: float) -> bool:
    return bool(np.any(np.abs(cmd - prev) > accel * dt + 1e-9))


@dataclass
class ReceiverFuzz:
    """What :func:`fuzz_receiver` saw: datagrams fed (and how many were mutated), samples
    handed out, exceptions raised and malformed samples handed out (both must be 0)."""

    fed: int = 0
    mutated: int = 0
    samples: int = 0
    raised: int = 0
    malformed: int = 0
    counted: int = 0  # datagrams the receiver's own statistics saw


_BAD_FLOATS = (b"\x7f\xc0\x00\x00", b"\x7f\x80\x00\x00", b"\x7f\x7f\xff\xff")  # NaN, inf, max


def mutate(rng: np.random.Generator, data: bytes) -> bytes:
    """One random mutation of a datagram (see the module docstring)."""
    b = bytearray(data)
    kind = rng.integers(6)
    if kind == 0:
        for i in rng.integers(0, len(b), rng.integers(1, 8)):
            b[i] ^= 1 << int(rng.integers(8))
    elif kind == 1:
        b = b[: rng.integers(0, len(b))]
    elif kind == 2:
        b += bytes(rng.integers(0, 256, rng.integers(1, 64)).tolist())
    elif kind == 3:
        b[int(rng.integers(4, min(24, len(b))))] = int(rng.integers(256))
    elif kind == 4 and len(b) > 28:
        i = int(rng.integers(24, len(b) - 4))
        b[i : i + 4] = _BAD_FLOATS[int(rng.integers(len(_BAD_FLOATS)))]
    else:
        b = bytearray(b"MXTP" + bytes(rng.integers(0, 256, rng.integers(0, 200)).tolist()))
    return bytes(b)


def _frames(rng: np.random.Generator) -> Iterator[tuple[int, MvnxFrame]]:
    k = 0
    while True:
        pos = np.tile([0.01 * math.sin(k / 30), 0.0, 1.3], (23, 1))
        quat = np.tile(yaw_quat(0.3 * math.sin(k / 50)), (23, 1))
        yield k, MvnxFrame(k, k * 16, 0, quat, pos, velocity=rng.normal(0, 0.1, (23, 3)))
        k += 1


def fuzz_receiver(datagrams: int, rng: np.random.Generator, mutated: float = 0.7) -> ReceiverFuzz:
    """Feed ``datagrams`` MVN datagrams (02, 20, 21 per frame), a fraction ``mutated`` of
    them mutated, to a socket-less receiver; take every sample it queues and check it."""
    report = ReceiverFuzz()
    rx = MvnReceiver(port=None)
    with MvnSender("127.0.0.1", 9) as tx:
        arrival = 0.0
        for counter, fr in _frames(rng):
            for d in tx.datagrams(fr, counter, counter * 16):
                if report.fed >= datagrams:
                    report.counted = rx.stats.datagrams
                    return report
                arrival += 1e-3
                bad = rng.random() < mutated
                report.mutated += bad
                report.fed += 1
                try:
                    rx.feed(mutate(rng, d) if bad else d, arrival)
                except Exception:
                    report.raised += 1
                while (s := rx.take()) is not None:
                    report.samples += 1
                    ok = np.all(np.isfinite(s.p)) and np.all(np.isfinite(s.q))
                    ok = ok and abs(np.linalg.norm(s.q) - 1.0) < 1e-9 and s.q[0] >= 0.0
                    for extra in (s.v, s.w):
                        ok = ok and (extra is None or bool(np.all(np.isfinite(extra))))
                    report.malformed += not ok
    report.counted = rx.stats.datagrams
    return report

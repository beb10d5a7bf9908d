"""The live compensation loop: one controller step per new torso sample, with a watchdog.

States: ``WAITING_STILL`` (zero command until the user has stood still for ``still_time``; then
the home frame is recorded from the mean of that window) → ``RUNNING`` (one controller step per
new sample). While running, if no *valid* sample (one the controller accepted) arrives for
``timeout`` the command becomes zero at once and the loop says why (``STALE_INPUT``); after
``rehome_after`` without one, or when the sender restarts, the loop goes back to waiting and
re-homes before moving again. A sample that jumps implausibly is rejected by the controller and
never followed.

The joint positions the controller needs come from the arm (``joints``: a callable returning the
latest measured positions, e.g. from ``/joint_states``) or, without one, from an
:class:`IntegratedArm` that integrates the commands (open loop, or the simulated arm with
``simulate=True``, which also reports the EE error the simulated arm would have).
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sracomp.app.integrated_arm import IntegratedArm
from sracomp.app.safety import InputState, JointResponse, Watchdog, check_stream_rate
from sracomp.app.sinks import CommandSink, sink_error
from sracomp.app.summary import LiveSummary
from sracomp.compensation.command import JointCommand
from sracomp.compensation.controller import INPUT_TIMEOUT, CompensationController, StepStatus
from sracomp.compensation.supervision import LoopState, Supervisor, rejection_reason
from sracomp.config import option
from sracomp.errors import ConfigError, SracompError
from sracomp.kinematics.reach import ReachShell, ee_targets_in_base
from sracomp.motion.stillness import STILL_ROTATION_TOLERANCE, StillnessDetector
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import FloatArray

#: Samples in a row without an advancing time stamp before the loop names the broken clock.
STUCK_SAMPLES = 30
#: Longest the final controlled stop may take before the zero command (s).
MAX_STOP_TIME = 1.0
#: The numbers of a message (masked to tell its kind: a rejection is said once per kind in a
#: row, not once per sample of a flood).
_NUMBERS = re.compile(r"[-+]?\d[\d.e+-]*")
#: A sender whose time stamps run faster or slower than this against the arrivals (over a
#: still window) is refused at homing: its clock is off, and every velocity, prediction and
#: homing wait computed from its stamps would be off by as much.
CLOCK_RATIO = 1.25
#: After a joint fault, once the arm stands and fresh readings come, the loop tries again this
#: long after the fault (s), at most JOINT_RETRIES times per homing (the rejoin capped): a
#: driver that stalled for a moment under load is not a reason to stop for good; one whose
#: readings stay frozen is caught again within 50 ms each time, and then held.
JOINT_RETRY_AFTER = 0.5
JOINT_RETRIES = 2
#: While homing waits, the loop says why this often (s): on the console and a node's log.
SAY_WAITING_EVERY = 5.0
#: Keepalive periods without a command after which the loop sends the command in force again
#: (status ``REPEATED``) while it waits for a late sample: the driver hears from the loop at
#: least every two periods, and a driver's own command timeout never fires while it runs.
REPEAT_PERIODS = 2.0


class SampleSource(Protocol):
    """Anything that hands out torso samples (the MVN receiver, a ROS subscriber, a test).

    A source that queues samples (the MVN receiver) also has ``take() -> TorsoSample | None``,
    the next queued sample without waiting: the loop then drains the queue each cycle, feeds
    the stillness test every sample while waiting, controls on the newest while running and
    counts the older ones as skipped.
    """

    last_arrival: float

    def poll(self, timeout: float) -> TorsoSample | None:
        """Wait up to ``timeout`` s; the next new sample or None."""
        ...


@dataclass(frozen=True)
class LiveConfig:
    """Parameters of the live loop."""

    still_time: float = option(1.0, "s", "stand still this long before homing, > 0")
    still_tolerance: float = option(0.01, "m", "'still' = within this of the mean position")
    still_rotation_tolerance: float = option(
        math.degrees(STILL_ROTATION_TOLERANCE), "deg", "... and turned at most this from the mean"
    )
    timeout: float = option(
        INPUT_TIMEOUT, "s", "zero command after this long without a valid sample"
    )
    rehome_after: float = option(2.0, "s", "re-home after this long without a valid sample")
    keepalive: float = option(1 / 60, "s", "period of the zero commands while waiting/stale")
    status_period: float = option(0.5, "s", "how often the status callback runs")
    max_batch: int = option(256, "", "most queued samples drained per cycle, >= 1")

    def __post_init__(self) -> None:
        for name in ("still_time", "still_tolerance", "still_rotation_tolerance", "timeout",
                     "keepalive", "status_period"):  # fmt: skip
            if not (getattr(self, name) > 0.0 and math.isfinite(getattr(self, name))):
                raise ConfigError(f"{name} must be a finite number > 0")
        if self.max_batch < 1:
            raise ConfigError("max_batch must be >= 1")
        if self.rehome_after < self.timeout:
            raise ConfigError("rehome_after must be >= timeout")


class LiveLoop:
    """Runs the controller on a live sample source and writes commands to sinks.

    ``on_sample(sample, q, arrival)``, if given, is called with every valid sample, the joint
    positions at its arrival (rad; :meth:`IntegratedArm.q_at`) and its arrival (s): a
    calibration session recorder (:class:`~sracomp.io.session_csv.SessionWriter`).

    ``joints`` gives the measured joint positions (rad, the arm's order; None: none yet or
    too old), ``joints_at`` when (this loop's clock, s) the state it gave last arrived: the
    loop then steps from that state advanced by the commands applied since
    (:meth:`IntegratedArm.rebase`); the check that the joints follow the commands uses the
    state as read. ``log_steps`` keeps each running step's time and
    torso sample in the summary (:attr:`LiveSummary.step_log`).
    """

    def __init__(
        self,
        source: SampleSource,
        controller: CompensationController,
        q0: FloatArray,
        sinks: Sequence[CommandSink],
        config: LiveConfig | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
        simulate: bool = False,
        on_status: Callable[[dict[str, object]], None] | None = None,
        on_message: Callable[[str], None] | None = None,
        restarts: Callable[[], int] = lambda: 0,
        joints: Callable[[], FloatArray | None] | None = None,
        joints_at: Callable[[], float] | None = None,
        sleep: Callable[[float], None] = time.sleep,
        on_sample: Callable[[TorsoSample, FloatArray, float], None] | None = None,
        log_steps: bool = False,
    ) -> None:
        self.source = source
        self.controller = controller
        self.config = config or LiveConfig()
        self.sinks = list(sinks)
        self.clock = clock
        self.simulate = simulate
        self.on_status = on_status
        self.on_message = on_message
        self._restarts = restarts
        self._restart_count = restarts()
        self._joints = joints
        self._joints_at = joints_at
        self._q_read: FloatArray | None = None  # the joints as read back, before rebase
        self._sleep = sleep
        self._on_sample = on_sample
        self._log_steps = log_steps
        self.arm = IntegratedArm(controller, q0)
        self.reach = ReachShell.of(controller.arm, np.asarray(q0, dtype=np.float64))
        self._reach_warned = False
        self.still = StillnessDetector(
            self.config.still_time,
            self.config.still_tolerance,
            math.radians(self.config.still_rotation_tolerance),
        )
        self.supervisor = Supervisor(controller, self.still)
        self.watchdog = Watchdog(self.config.timeout, self.config.rehome_after)
        self.response = JointResponse()
        self._frozen_q: FloatArray | None = None  # joints that did not answer, until they move
        self._joint_fault_at = -math.inf  # loop clock (s) of the last joint fault
        self._joint_retries = 0  # since the last homing
        self.summary = LiveSummary()
        self._seq = 0
        self._zero = np.zeros(controller.n)
        self._last_hold_at = -math.inf
        self._last_emit_at = -math.inf
        self._stale_announced = False
        self._stale_zeroed = False
        self._home_ee: FloatArray | None = None
        self._home_p: FloatArray | None = None
        self._q_home: FloatArray | None = None
        self._last_status = -math.inf
        self._last_hold: tuple[str, str] | None = None  # the last command's, if a hold
        self._return_said = False
        self._last_rejection = ""
        self._waiting_said_at = -math.inf  # set when waiting starts
        self._last_reason = ""  # of the last command sent

    @property
    def state(self) -> LoopState:
        """Where the loop is: ``WAITING_STILL`` or ``RUNNING`` (:class:`Supervisor`)."""
        return self.supervisor.state

    # ------------------------------------------------------------------ output
    def _say(self, text: str) -> None:
        self.summary.messages.append(text)
        if self.on_message is not None:
            self.on_message(text)

    def _emit(
        self,
        t: float,
        qdot: FloatArray,
        status: str,
        reason: str,
        now: float,
        *,
        hold: bool = False,
    ) -> None:
        """Write one command to every sink. ``hold``: a command of the loop's own (not a
        compensating one), whose period the keepalive counts from."""
        cmd = JointCommand(self._seq, t, np.array(qdot), status, reason, self.arm.q.copy())
        self._seq += 1
        self.arm.apply(cmd.qdot, now)
        for sink in self.sinks:
            try:
                sink.write(cmd)
            except (OSError, ValueError) as exc:  # ValueError: a closed stream
                raise sink_error(sink, exc) from None
        self.summary.commands += 1
        self._last_emit_at = now
        self._last_hold = (status, reason) if hold else None
        self._last_reason = reason
        if cmd.is_zero:
            self.summary.zero_commands += 1
        if hold or cmd.is_zero:
            self._last_hold_at = now

    def _hold(self, t: float, status: str, reason: str, now: float) -> None:
        """Hold the arm: the controller's controlled stop (zero at once without acceleration
        limits, else decelerating at them, one period per command)."""
        self._emit(t, self.controller.brake(), status, reason, now, hold=True)

    def _hold_keepalive(self, t: float, status: str, reason: str, now: float) -> None:
        if now - self._last_hold_at >= self.config.keepalive - 1e-9:
            self._hold(t, status, reason, now)

    # ------------------------------------------------------------------ events
    def _start_waiting(self, why: str) -> None:
        self.supervisor.wait()
        self.response.reset()
        self._say(why)

    def _joints_answer(self, t: float, q_meas: FloatArray, now: float) -> bool:
        """With measured joints: False (and the arm held) while they do not follow the
        commands (:class:`~sracomp.app.safety.JointResponse`). Readings that move once the
        arm is held at rest make the loop re-home; once the arm stands with fresh readings, it tries
        again after JOINT_RETRY_AFTER (at most JOINT_RETRIES times per homing, within the
        re-home time), the rejoin capped."""
        if self._frozen_q is not None:
            if np.any(self.arm.command):  # still braking: the readings may follow that
                self._frozen_q = np.array(q_meas, dtype=np.float64)
            elif np.any(np.abs(q_meas - self._frozen_q) > 1e-6):  # moved while held
                self._frozen_q = None
                self._start_waiting("the joint readings move while the arm is held: waiting "
                                    "to re-home")  # fmt: skip
                return False
            if self._may_retry_joints(now):
                return True
            self._hold_keepalive(t, LoopState.JOINTS_NOT_ANSWERING, "the joints do not follow the "
                                 "commands: holding", now)  # fmt: skip
            return False
        read_at = self._joints_at() if self._joints_at is not None else None
        bad = self.response.check(now, q_meas, self.arm.command, read_at)
        if bad is None:
            return True
        self.summary.joint_faults += 1
        self._frozen_q = np.array(q_meas, dtype=np.float64)
        self._joint_fault_at = now
        reason = (
            f"joint fault: joint {self.controller.arm.joint_names[bad]} {self.response.why}: "
            "stopping until the readings move"
        )
        self._hold(t, LoopState.JOINTS_NOT_ANSWERING, reason, now)
        self._say(reason)
        return False

    def _may_retry_joints(self, now: float) -> bool:
        """After a joint fault, with the arm at rest and fresh readings: resume (True) when
        the retry is due and allowed, the rejoin capped; said in one line."""
        since = now - self._joint_fault_at
        if (np.any(self.arm.command) or since < JOINT_RETRY_AFTER - 1e-9
                or self._joint_retries >= JOINT_RETRIES
                or since >= self.config.rehome_after):  # fmt: skip
            return False
        self._joint_retries += 1
        self._frozen_q = None
        self.response.reset()
        self.supervisor.fault(now)
        self._say(
            f"joint fault: the arm stands and fresh joint readings come: trying again "
            f"({self._joint_retries} of {JOINT_RETRIES} since homing), the rejoin capped"
        )
        return True

    def _measured_q(self) -> FloatArray | None:
        """The joint positions to control from: integrated, or measured if a source is given
        — and when the source says when its state arrived (``joints_at``), that state
        advanced by the commands applied since (:meth:`IntegratedArm.rebase`): a driver's
        ``/joint_states`` at 250 Hz is up to 4 ms old when a torso sample is handled."""
        if self._joints is None:
            return self.arm.q
        q = self._joints()
        if q is None:
            self._q_read = None
            return None
        self._q_read = np.array(q, dtype=np.float64)
        if self._joints_at is None:
            self.arm.q = self._q_read.copy()
        else:
            self.arm.rebase(self._q_read, self._joints_at())
        return self.arm.q.copy()

    def newest_of(self, sample: TorsoSample) -> TorsoSample:
        """Drain what the source has queued after ``sample`` (at most ``max_batch``); return
        the newest. Older ones feed the stillness test while waiting, or count as skipped."""
        take = getattr(self.source, "take", None)
        if take is None:
            return sample
        for _ in range(self.config.max_batch):
            arrival = self.source.last_arrival  # ``sample``'s, before take() moves it on
            newer = take()
            if newer is None:
                break
            self.summary.samples += 1
            if self.state == LoopState.WAITING_STILL:
                if sample.is_valid():
                    self.still.add(sample, arrival if math.isfinite(arrival) else self.clock())
            else:
                self.summary.skipped += 1
            sample = newer
        return sample

    def handle_sample(self, sample: TorsoSample, now: float) -> None:
        """One new sample, handled at ``now`` (loop clock). Its arrival is the source's
        ``last_arrival`` (same clock; ``now`` if the source does not know): a sample older
        than the timeout by then is stale — counted, never followed (the watchdog decides)."""
        self.summary.samples += 1
        arrival = self.source.last_arrival
        if not math.isfinite(arrival):
            arrival = now
        elif now - arrival > self.config.timeout:
            self.summary.stale_samples += 1
            self._stale_sample(sample, now - arrival, now)
            return
        self.arm.advance(now)
        q_meas = self._measured_q()
        if q_meas is not None and self._on_sample is not None and sample.is_valid():
            # the joints when the torso was where the sample says (its arrival)
            self._on_sample(sample, self.arm.q_at(arrival), arrival)
        if q_meas is None:
            if sample.is_valid() and self.state == LoopState.RUNNING:
                self.watchdog.feed(now)  # the hold is the joints', not the torso's
                self.supervisor.fault(now)  # and the rejoin after it is capped
            self._hold(sample.t, LoopState.WAITING_JOINTS, "joint fault: no joint state "
                       "received yet, or the last is too old", now)  # fmt: skip
            return
        restarts = self._restarts()
        if restarts != self._restart_count:
            self._restart_count = restarts
            if self.state == LoopState.RUNNING:
                self._start_waiting("the sender restarted: waiting to re-home")
        if self.state == LoopState.WAITING_STILL:
            self._waiting_sample(sample, q_meas, arrival, now)
            return
        if (
            self._joints is not None
            and self._q_read is not None
            and not self._joints_answer(sample.t, self._q_read, now)
        ):
            if sample.is_valid():  # the torso input is fine: the hold is the joints'
                self.watchdog.feed(now)
            return
        self._running_sample(sample, q_meas, arrival, now)

    def _waiting_sample(
        self, sample: TorsoSample, q_meas: FloatArray, arrival: float, now: float
    ) -> None:
        """A sample while waiting for the wearer to stand still: homes once they have (the
        zero ``HOMED`` command), else holds the arm and says why it waits."""
        if sample.is_valid():
            self.watchdog.feed(now)
            still = self.supervisor.still_enough(sample, arrival=arrival)
            self._check_clock()
            if (still or self.supervisor.returning) and self.supervisor.needs_return(q_meas):
                self._return(sample.t, q_meas, now)
                return
            if still:
                check_stream_rate(self.still.interval(), self.controller.config.dt)
                self.supervisor.home(q_meas, arrival, last=sample)
                self.summary.homings += 1
                self._stale_announced = False
                self._q_home = self.arm.q.copy()
                self._home_ee = self.arm.ee_world(sample)
                self.summary.home_ee = self._home_ee.tolist()
                self._home_p = sample.p.copy()
                self._reach_warned = False
                self._return_said = False
                self._joint_retries = 0
                self._waiting_said_at = -math.inf
                self._say(f"homed after {self.config.still_time:g} s standing still")
                self._emit(sample.t, self._zero, LoopState.HOMED, "", now)
                return
        reason = self._waiting_reason()
        if not math.isfinite(self._waiting_said_at):
            self._waiting_said_at = now
        elif now - self._waiting_said_at >= SAY_WAITING_EVERY:
            self._waiting_said_at = now
            self._say(reason)
        if self.still.stuck >= STUCK_SAMPLES:
            reason = (
                f"the torso samples' time stamps do not advance ({self.still.stuck} in a "
                f"row, now {sample.t:g} s): the sender's time code is stuck or running "
                "backwards; cannot home"
            )
            if self.still.stuck == STUCK_SAMPLES:
                self._say(reason)
        self._hold(sample.t, LoopState.WAITING_STILL, reason, now)

    def _waiting_reason(self) -> str:
        """Why the loop waits: the still time so far, or how much the wearer moves."""
        window = self.config.still_time
        if self.still.still_for() >= window:  # a covered window, not still: say how far
            dist, angle = self.still.motion()
            return (
                f"waiting for the user to stand still (moving: {1000 * dist:.0f} mm, "
                f"{math.degrees(angle):.1f}° from the mean of the last {window:g} s; tolerance "
                f"{1000 * self.config.still_tolerance:.0f} mm, "
                f"{self.config.still_rotation_tolerance:g}°)"
            )
        return f"waiting for the user to stand still ({self.still.still_for():.1f} of {window:g} s)"

    def _check_clock(self) -> None:
        """Refuse a sender whose time stamps run off the arrivals by more than CLOCK_RATIO
        over a still window's worth of arrivals (raises :class:`ConfigError`, one line)."""
        ratio = self.still.clock_ratio()
        if math.isnan(ratio) or 1.0 / CLOCK_RATIO <= ratio <= CLOCK_RATIO:
            return
        raise ConfigError(
            f"the torso samples' time stamps run {ratio:.3g}x the loop's clock over "
            f"{self.still.arrival_span():.2g} s of arrivals (allowed {1 / CLOCK_RATIO:g}-"
            f"{CLOCK_RATIO:g}x): the sender's clock is off; refusing to home on it"
        )

    def _return(self, t: float, q: FloatArray, now: float) -> None:
        """One command of the return to the working posture before a re-home (said once)."""
        if not self._return_said:
            self._return_said = True
            margin, sigma = self.controller.posture_quality(q)
            assert self.supervisor.work is not None
            _, w_margin, w_sigma = self.supervisor.work
            self.summary.returns += 1
            self._say(
                f"re-homing from a posture worse than the working one (joint margin "
                f"{margin:.2f} rad, σ_min {sigma:.3f} m/rad; working {w_margin:.2f} rad, "
                f"{w_sigma:.3f} m/rad): returning to it at "
                f"{self.supervisor.recovery.return_speed:g} rad/s first"
            )
        qdot = self.supervisor.return_command(q)
        self._emit(t, qdot, LoopState.RETURNING, "returning to the working posture before "
                   "re-homing", now, hold=True)  # fmt: skip

    def _running_sample(
        self, sample: TorsoSample, q_meas: FloatArray, arrival: float, now: float
    ) -> None:
        """A sample while running: the controller's step, sent — or, for a refused sample,
        its controlled stop; a refusal that lasted waits to re-home (:class:`Supervisor`)."""
        qdot = self.supervisor.step(sample, q_meas, arrival)
        status = self.controller.status
        if status & StepStatus.REHOME_REQUIRED:
            self.summary.rejected += 1
            self.summary.rehomes_required += 1
            self._emit(sample.t, qdot, LoopState.REHOMING, "implausible torso jump persisted", now,
                       hold=True)  # fmt: skip
            self.response.reset()
            self._say(
                "the torso sample stayed implausibly far from the last accepted one for "
                f"{1000 * self.controller.config.plausibility_horizon:.0f} ms: never following "
                "it; waiting for the user to stand still to re-home"
            )
            return
        if status.halted:
            self.summary.rejected += 1
            reason = rejection_reason(self.controller, sample, arrival)
            kind = _NUMBERS.sub("#", reason)  # said once per kind of rejection in a row
            if kind != self._last_rejection:
                self._last_rejection = kind
                self._say(reason)
            self._emit(sample.t, qdot, status.name or LoopState.HALTED, reason, now, hold=True)
            return
        self._last_rejection = ""
        self.watchdog.feed(now)
        self._check_reach(sample)
        if self._stale_announced:
            self._say("valid samples again: compensating")
            self._stale_announced = False
        self._emit(sample.t, qdot, status.name or "OK", "", now)
        self._count_step(sample, arrival, now)

    def _count_step(self, sample: TorsoSample, arrival: float, now: float) -> None:
        """The summary's counts, latencies and (simulated or measured joints) EE errors of one
        compensating step, the EE taken when the torso was where the sample says."""
        self.summary.steps += 1
        clear = self.controller.clearance
        if clear is not None and clear[0] < self.summary.min_clearance:
            self.summary.min_clearance = clear[0]
            self.summary.min_clearance_pair = f"{clear[1]} ~ {clear[2]}"
        if math.isnan(self.summary.first_step_at):
            self.summary.first_step_at = now
        self.summary.last_step_at = now
        if not math.isnan(self.source.last_arrival):
            self.summary.latencies.append(self.clock() - self.source.last_arrival)
        if self._log_steps:
            self.summary.step_log.append(
                [now, arrival, sample.t, *sample.p.tolist(), *sample.q.tolist()]
            )
        measured = self._joints is not None  # the arm's joints as read back (ROS, --joints)
        if (self.simulate or measured) and self._home_ee is not None and self._q_home is not None:
            ee = self.arm.ee_world(sample, self.arm.q_at(arrival))
            self.summary.ee_errors.append(float(np.linalg.norm(ee - self._home_ee)))
            if measured and self._joints_at is not None and self._q_read is not None:
                read = self.arm.ee_world(sample, self._q_read)
                self.summary.read_back_errors.append(float(np.linalg.norm(read - self._home_ee)))
            held = self.arm.ee_world(sample, self._q_home)
            self.summary.none_errors.append(float(np.linalg.norm(held - self._home_ee)))

    def _stale_sample(self, sample: TorsoSample, age: float, now: float) -> None:
        """A sample that arrived ``age`` s ago, more than the timeout: the loop is behind its
        input (a flood, a stall), so the command in force is as old: hold the arm at once."""
        self.arm.advance(now)
        if self.state != LoopState.RUNNING:
            self._hold_keepalive(sample.t, LoopState.WAITING_STILL, "stale torso samples", now)
            return
        reason = (
            f"torso sample arrived {1000 * age:.0f} ms ago "
            f"(timeout {1000 * self.config.timeout:.0f} ms): holding the arm"
        )
        self._hold_stale(sample.t, reason, now)

    def _brake_at(self) -> float:
        """When (loop clock) the controlled stop for missing input begins if nothing valid
        arrives: early enough that its zero comes by the timeout
        (:meth:`~sracomp.compensation.controller.CompensationController.brake_after`)."""
        if self.watchdog.last_valid is None:
            return -math.inf
        return self.watchdog.last_valid + self.controller.brake_after(self.config.timeout)

    def _repeat_at(self) -> float:
        """When (loop clock) the command in force is sent again if no sample comes."""
        return self._last_emit_at + REPEAT_PERIODS * self.config.keepalive

    def _hold_stale(self, t: float, reason: str, now: float) -> None:
        """Hold the arm for stale input: said (and counted) once per stale spell, then the
        keepalive holds; the time from the last valid sample to the zero command is the stale
        reaction."""
        if not self._stale_announced:
            self._stale_announced = True
            self._stale_zeroed = False
            self.supervisor.fault(now)
            self.summary.stale_events += 1
            self._hold(t, LoopState.STALE_INPUT, reason, now)
            self._say(reason)
        else:
            self._hold_keepalive(t, LoopState.STALE_INPUT, reason, now)
        if not self._stale_zeroed and not np.any(self.arm.command):
            self._stale_zeroed = True
            self.summary.stale_reactions.append(now - (self.watchdog.last_valid or now))

    def _check_reach(self, sample: TorsoSample) -> None:
        """Count (and say once per homing) a torso pose that puts the home EE out of reach."""
        if self._home_ee is None or self._home_p is None:
            return
        target = ee_targets_in_base(
            self.controller.mount, sample.p[None], sample.q[None], self._home_ee
        )
        margin = float(self.reach.margin(target)[0])
        if margin >= 0.0:
            return
        self.summary.out_of_reach += 1
        if not self._reach_warned:
            self._reach_warned = True
            self._say(
                f"warning: the wearer is {np.linalg.norm(sample.p - self._home_p):.2f} m from "
                f"home: the EE would have to be {-margin:.2f} m beyond the arm's reach "
                f"({self.reach.r_max:.2f} m); compensation cannot hold it there"
            )

    def handle_idle(self, now: float) -> None:
        """No new sample: check the watchdog at ``now``."""
        self.arm.advance(now)
        state = self.watchdog.state(now)
        t = self.controller.home.t0 if self.controller.home is not None else 0.0
        if self.state == LoopState.RUNNING:
            if state is InputState.LOST:
                self.summary.stale_events += not self._stale_announced
                self._hold(t, LoopState.REHOMING, "input lost: re-homing required", now)
                self._start_waiting(
                    f"no valid torso sample for more than {self.config.rehome_after:g} s: "
                    "waiting for the user to stand still to re-home"
                )
            elif (state is InputState.STALE or self._stale_announced
                  or now >= self._brake_at() - 1e-9):  # fmt: skip
                age = now - (self.watchdog.last_valid or now)
                reason = (
                    f"no valid torso sample for {1000 * age:.0f} ms "
                    f"(timeout {1000 * self.config.timeout:.0f} ms): holding the arm"
                )
                self._hold_stale(t, reason, now)
            elif self._last_hold is not None:  # a stop in progress goes on, not repeated
                self._hold_keepalive(t, *self._last_hold, now)
            elif now >= self._repeat_at() - 1e-9:
                self._emit(t, self.arm.command, LoopState.REPEATED, "no new torso sample for "
                           f"{1000 * (now - self._last_emit_at):.0f} ms: the command in force "
                           "again", now)  # fmt: skip
        elif self.supervisor.returning:
            if now - self._last_hold_at >= self.config.keepalive - 1e-9:
                self._return(t, self.arm.q, now)
        else:
            self._hold_keepalive(t, LoopState.WAITING_STILL, "waiting for torso samples", now)

    def next_wait(self, now: float) -> float:
        """How long the next poll may block (s)."""
        # the next keepalive zero is due one keepalive period after the last one
        wait = max(0.0, self._last_hold_at + self.config.keepalive - now)
        if (
            self.state == LoopState.RUNNING
            and not self._stale_announced
            and self.watchdog.state(now) is InputState.FRESH
        ):
            wait = max(0.0, min(self._brake_at(), self._repeat_at()) - now + 1e-4)
        return min(wait, self.config.status_period)

    def _status(self, now: float) -> None:
        if self.on_status is None or now - self._last_status < self.config.status_period:
            return
        self._last_status = now
        s = self.summary
        clear = self.controller.clearance  # keep_clear: the last step's nearest link and part
        self.on_status(
            {
                "state": self.state,
                "samples": s.samples,
                "commands": s.commands,
                "skipped": s.skipped,
                "latency_ms": (
                    1000 * float(np.mean(s.latencies.newest(60))) if s.latencies else None
                ),
                "ee_error_mm": 1000 * s.ee_errors.last if s.ee_errors else None,
                "ee_error_rms_mm": 1000 * s.rms_ee_error if s.ee_errors else None,
                "stale_reaction_ms": 1000 * s.stale_reactions.last if s.stale_reactions else None,
                "controller": self.controller.status.name,
                "reason": self._last_reason,
                "clearance_mm": None if clear is None else 1000 * clear[0],
                "clearance_pair": "" if clear is None else f"{clear[1]} ~ {clear[2]}",
            }
        )

    def run(
        self, duration: float | None = None, should_stop: Callable[[], bool] = lambda: False
    ) -> LiveSummary:
        """Run until ``duration`` s have passed or ``should_stop()``; then send one zero command.

        Every way out — the end, a stop request (signals set ``should_stop``), an error in a
        sink or anywhere in the loop — ends in :meth:`stop`: the last command every sink gets
        is a zero with status ``STOPPED``. A sink that fails is reported as a
        :class:`~sracomp.errors.SracompError` naming it, after the others got their zero.

        Returns the summary.
        """
        start = self.clock()
        self._say("waiting for the user to stand still to record the home frame")
        failure: BaseException | None = None
        try:
            while not should_stop():
                now = self.clock()
                if duration is not None and now - start >= duration:
                    break
                sample = self.source.poll(self.next_wait(now))
                now = self.clock()
                if sample is not None:
                    self.handle_sample(self.newest_of(sample), now)
                else:
                    self.handle_idle(now)
                self._status(now)
        except BaseException as exc:
            failure = exc
            raise
        finally:
            problem = self.stop(self.clock())
            if problem is not None and failure is None:
                raise problem
        return self.summary

    def stop(self, now: float) -> SracompError | None:
        """Send the zero ``STOPPED`` command to every sink and close them, each on its own (a
        failing sink does not keep the others from their zero); with acceleration limits,
        ``STOPPING`` commands that decelerate at them come first. Returns the first failure
        as a one-line error naming the sink, or None."""
        problem: SracompError | None = None

        def send(qdot: FloatArray, status: str, reason: str) -> None:
            nonlocal problem
            cmd = JointCommand(self._seq, 0.0, qdot.copy(), status, reason, self.arm.q.copy())
            self._seq += 1
            self.summary.commands += 1
            self.summary.zero_commands += cmd.is_zero
            for sink in self.sinks:
                try:
                    sink.write(cmd)
                except (OSError, ValueError) as exc:
                    problem = problem or sink_error(sink, exc)

        # with acceleration limits the arm decelerates at them first (at most MAX_STOP_TIME)
        for _ in range(math.ceil(MAX_STOP_TIME / self.config.keepalive)):
            qdot = self.controller.brake()
            if not np.any(qdot):
                break
            send(qdot, LoopState.STOPPING, "loop stopping: decelerating at the acceleration limits")
            self._sleep(self.config.keepalive)
        send(self._zero, LoopState.STOPPED, "loop stopped")
        for sink in self.sinks:
            try:
                sink.close()
            except (OSError, ValueError) as exc:
                problem = problem or sink_error(sink, exc)
        return problem

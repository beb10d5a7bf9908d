"""The one simulation loop: homing, then one controller step per sensor sample, the command
held by a *plant* until the next sample arrives. The kinematic simulator and the MuJoCo engine
are two plants of this loop; homing, status, the input watchdog and Δp_E logging live here
once.

Samples may arrive irregularly (lost packets, latency jitter: the ``suit`` conditions): the
command is held from one arrival to the next, as the live loop does, and a gap that reaches
the live watchdog's braking point (so that the stop ends by its timeout, :data:`INPUT_TIMEOUT`)
gets the controller's controlled stop
(:meth:`~sracomp.compensation.controller.CompensationController.brake`) until the next sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np

from sracomp.compensation.controller import INPUT_TIMEOUT, CompensationController, StepStatus
from sracomp.compensation.supervision import Supervisor
from sracomp.kinematics.arm import JointLimits
from sracomp.kinematics.mount import Mount
from sracomp.motion.sensor import Sampler
from sracomp.motion.stillness import StillnessDetector
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory
from sracomp.spatial import FloatArray, matrix_to_quat, quat_to_matrix


class Plant(Protocol):
    """What moves the arm in a simulation: it reports the joint positions the controller
    measures, where the EE truly is, and holds each command until a given time (logging what
    it needs)."""

    def measured_q(self) -> FloatArray:
        """The joint positions the controller sees now (rad)."""
        ...

    def ee_world(self) -> tuple[FloatArray, FloatArray]:
        """The EE's true pose in Σ_I now, from the true torso and the true mount: position (m)
        and orientation (w, x, y, z)."""
        ...

    def hold(self, qdot: FloatArray, until: float) -> None:
        """Apply ``qdot`` (rad/s) from the plant's present time until ``until`` (s, the run's
        clock; ``math.inf``: to the end of its log)."""
        ...


@dataclass
class LoopLog:
    """Per control step: its time (s), the torso position the controller received (m, Σ_I),
    status bits, the controller's Δp_E (m, Σ_H,t0); the homing time (s); the **reference**
    every error is measured from — the EE's true pose in Σ_I at the homing instant, where it
    really was when the controller recorded its home frame (``home_ee_p`` m, ``home_ee_q``
    w, x, y, z; NaN if it never homed), from the plant, not from the controller's state; the
    EE pose the controller holds, from its (final, possibly refined) home frame
    (``held_ee_p``, ``held_ee_q``: a diagnostic, the homing error is their difference from
    the reference); that home frame's R_I^{H,t0} (identity if it never homed); the controlled
    joints' names and limits."""

    control_t: FloatArray
    sample_p: FloatArray
    status: np.ndarray
    dp_e: FloatArray
    t_home: float
    home_ee_p: FloatArray
    home_ee_q: FloatArray
    held_ee_p: FloatArray
    held_ee_q: FloatArray
    home_r: FloatArray
    joint_names: list[str]
    limits: JointLimits

    def result_fields(self) -> dict[str, object]:
        """These fields by name, as :class:`~sracomp.sim.kinematic.SimulationResult` takes them
        (both plants' results carry the loop's log unchanged)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def homing_target(
    controller: CompensationController, mount: Mount | None = None
) -> tuple[FloatArray, FloatArray]:
    """The EE pose in Σ_I that ``controller`` holds: its home torso pose ∘ mount ∘ the EE pose
    in Σ_B at homing (Δp_E = 0 and ΔQ = identity there, by the definitions of Section IV-B).
    ``mount``: the arm's true mount when it differs from the controller's (a mount error).
    A diagnostic: runs are scored against the plant's true EE pose at homing
    (:attr:`LoopLog.home_ee_p`), which a wrong home estimate does not move."""
    home = controller.home
    if home is None:
        return np.full(3, np.nan), np.full(4, np.nan)
    p, r = (mount or controller.mount).ee_in_world(
        home.p_h0, home.r_i_h0.T, home.p_e0_b, quat_to_matrix(home.q_e0_b)
    )
    return p, matrix_to_quat(r)


def sense(
    controller: CompensationController, trajectory: TorsoTrajectory, sensor: Sampler
) -> tuple[list[TorsoSample], FloatArray, FloatArray, float]:
    """What the controller receives of ``trajectory`` through ``sensor``: the samples, their
    arrival times (s), the nominal instants ``k / rate`` (s, a plant's logging grid) and the
    control period (s), which must equal ``controller.config.dt``."""
    period = 1.0 / sensor.rate
    if abs(period - controller.config.dt) > 1e-12:
        raise ValueError(
            f"controller period {controller.config.dt} s does not match the sensor's {period} s"
        )
    samples, arrivals = sensor.observe(trajectory)
    return samples, arrivals, sensor.arrival_times(trajectory.duration), period


def _hold_until(plant: Plant, sup: Supervisor, cmd: FloatArray,
                arrival: float, t_next: float, timeout: float | None) -> None:  # fmt: skip
    """Hold ``cmd`` from ``arrival`` until the next sample arrives (``t_next``, s) — with the
    live watchdog (``timeout`` s; None before homing: nothing to stop) at most until its
    controlled stop begins, then that stop one period at a time until the next sample (a
    fault: the rejoin after it is capped, :meth:`Supervisor.fault`)."""
    controller = sup.controller
    if timeout is None or t_next == math.inf:
        plant.hold(cmd, t_next)
        return
    t_out = arrival + controller.brake_after(timeout)
    if t_next <= t_out + 1e-9:
        plant.hold(cmd, t_next)
        return
    plant.hold(cmd, t_out)
    if sup.running:
        sup.fault(t_out)
    t, period = t_out, controller.config.dt
    while t < t_next:  # the watchdog: a controlled stop until the next sample
        plant.hold(np.array(controller.brake()), min(t + period, t_next))
        t += period


def control_loop(
    controller: CompensationController,
    samples: Sequence[TorsoSample],
    arrivals: FloatArray,
    plant: Plant,
    *,
    home_window: float = 0.5,
    progress: Callable[[float], None] | None = None,
    progress_every: int = 256,
    true_mount: Mount | None = None,
    timeout: float = INPUT_TIMEOUT,
    home_at: float | None = None,
) -> LoopLog:
    """Run ``controller`` on ``samples`` (arriving at ``arrivals``, s) against ``plant``; the
    command of each sample is held until the next one arrives, at most until the live
    watchdog's controlled stop begins (early enough that its zero comes by ``timeout`` s,
    :meth:`~sracomp.compensation.controller.CompensationController.brake_after`) — then the
    controlled stop until the next.

    Homing (:class:`~sracomp.compensation.supervision.Supervisor`, as the live loop homes):
    the controller records Σ_H,t0 once the user has stood still (position and
    orientation, :class:`~sracomp.motion.stillness.StillnessDetector`) for ``home_window``
    seconds, from the mean of that still window — the first one, wherever the take puts it (a
    take that starts moving is homed when it first stops); the gate then judges the next
    sample against the newest one received. Until then the arm holds still. ``home_at`` (s,
    the arrivals' clock): home at the first sample arriving then or later, from the last
    ``home_window`` s of samples, still or not (a take that is never still: see
    :func:`~sracomp.motion.stillness.homing_plan`). A sample refused for the plausibility
    horizon (``REHOME_REQUIRED``) sends the loop back to waiting, as live: the arm brakes, and
    homes again once the user stands still (never forced; every error is still measured from
    the first homing's EE pose) — from the working posture: an arm whose posture is worse
    first returns there slowly (:meth:`Supervisor.needs_return`). After a refused sample or
    the watchdog's stop the rejoin is capped at the speed before it
    (:class:`~sracomp.compensation.recovery.Recovery`). ``true_mount``: the plant's mount
    when it differs from the controller's (for the held-pose diagnostic).
    """
    k_total = len(samples)
    n = controller.n
    status = np.zeros(k_total, dtype=np.int64)
    dp_e = np.zeros((k_total, 3))
    zero = np.zeros(n)
    homed, t_home = False, 0.0  # homed at least once: the reference is its EE pose
    ref_p, ref_q = np.full(3, np.nan), np.full(4, np.nan)
    sup = Supervisor(controller, StillnessDetector(home_window))
    if k_total:
        plant.hold(zero, float(arrivals[0]))  # nothing has arrived yet
    for k in range(k_total):
        sample, arrival = samples[k], float(arrivals[k])
        if not sup.running:
            # before the first homing the arm is at rest; waiting to re-home, it brakes
            cmd = np.array(controller.brake()) if homed else zero
            forced = not homed and home_at is not None and arrival >= home_at - 1e-9
            still = sup.still_enough(sample, forced)
            if (still or sup.returning) and sup.needs_return(plant.measured_q()):
                cmd = np.array(sup.return_command(plant.measured_q()))
            elif still:
                sup.home(plant.measured_q(), arrival, last=sample)
                if not homed:  # the one reference every error is measured from
                    homed, t_home = True, arrival
                    ref_p, ref_q = plant.ee_world()  # where the EE really is at homing
            status[k] = int(StepStatus.NOT_HOMED)
        else:
            cmd = np.array(sup.step(sample, plant.measured_q(), arrival))
            status[k] = int(controller.status)
            dp_e[k] = controller.dp_e
        t_next = float(arrivals[k + 1]) if k + 1 < k_total else math.inf
        _hold_until(plant, sup, cmd, arrival, t_next, timeout if homed else None)
        if progress is not None and k % progress_every == 0:
            progress(k / k_total)
    if progress is not None:
        progress(1.0)
    home_r = controller.home.r_i_h0 if controller.home is not None else np.eye(3)
    return LoopLog(
        np.asarray(arrivals),
        np.array([s.p for s in samples]),
        status,
        dp_e,
        t_home,
        np.asarray(ref_p, dtype=np.float64),
        np.asarray(ref_q, dtype=np.float64),
        *homing_target(controller, true_mount),
        np.array(home_r),
        controller.arm.joint_names,
        controller.limits,
    )

"""The peer: Pink (``pin-pink``) differential IK as the method ``pink``.

What a user who does not have sracomp would write with the library they would otherwise use:
a ``FrameTask`` on the EE (high position cost, low orientation cost) whose target is the pose
the EE must reach by the end of the step to be where it was at homing, a ``PostureTask``
towards the working posture, and Pink's configuration and velocity limits. ``solve_ik`` then
returns the joint velocities. It runs inside sracomp's controller loop with the same estimator
and limits, so the comparison is of the IK alone.

Optional: ``pip install pin-pink`` (the package's ``peer`` extra).
"""

from __future__ import annotations

import numpy as np

from sracomp.errors import ConfigError
from sracomp.kinematics.arm import ArmModel, JointLimits
from sracomp.spatial import FloatArray


class PinkSolver:
    """Pink's ``solve_ik`` on a FrameTask + PostureTask with configuration and velocity limits.

    Args:
        arm: the arm model (Pink works on its Pinocchio model, root = the URDF root).
        limits: the joint limits to enforce (the condition set's speed limit included).
        position_cost: FrameTask position cost ([cost] / [m]).
        orientation_cost: FrameTask orientation cost ([cost] / [rad]).
        posture_cost: PostureTask cost ([cost] / [rad]).
        solver: QP backend name for qpsolvers (``daqp`` by default, ``proxqp``, ``quadprog``...).
        gain: the FrameTask's gain α ∈ (0, 1]: the share of the EE error closed in one step
            (1, Pink's default, closes it all: dead-beat; with acceleration limits it then
            catches up at the end of each acceleration-limited ramp — 1.00–1.08 rad/s on the
            Gen3 lite at a step-start 5 cm sway, 0.92 at α = 0.5).
    """

    needs_target = True
    enforces_limits = True

    def __init__(
        self,
        arm: ArmModel,
        limits: JointLimits,
        position_cost: float = 1.0,
        orientation_cost: float = 0.1,
        posture_cost: float = 1e-3,
        solver: str = "daqp",
        gain: float = 1.0,
    ) -> None:
        try:
            import pinocchio as pin
            from pink import Configuration, solve_ik
            from pink.limits import ConfigurationLimit, VelocityLimit
            from pink.tasks import FrameTask, PostureTask
        except ImportError as exc:
            raise ConfigError(
                f"method 'pink' needs the pin-pink package ({exc}); pip install pin-pink"
            ) from None
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise ConfigError(
                f"QP solver {solver!r} is not installed for Pink; available: "
                f"{', '.join(qpsolvers.available_solvers)}"
            )
        self._pin = pin
        self._solve_ik = solve_ik
        self._configuration_cls = Configuration
        self.arm = arm
        self.solver = solver
        model = arm.model.copy()
        finite = np.isfinite(limits.lower) & np.isfinite(limits.upper)
        model.lowerPositionLimit = np.where(finite, limits.lower, -1e4)
        model.upperPositionLimit = np.where(finite, limits.upper, 1e4)
        model.velocityLimit = np.array(limits.velocity)
        self.model = model
        self.data = model.createData()
        self.frame_task = FrameTask(
            arm.ee_frame, position_cost=position_cost, orientation_cost=orientation_cost,
            gain=gain,
        )
        self.posture_task = PostureTask(cost=posture_cost)
        self._velocity = VelocityLimit(model)
        self.limits = [ConfigurationLimit(model), self._velocity]
        self._r_root_b = arm.base_rotation_in_root()
        self._p_root_b = arm.base_position_in_root()
        self._posture_set = False
        self.name = "pink"

    def follow_speed_limits(self, speed: FloatArray) -> None:
        """Bound Pink's ``VelocityLimit`` by ``speed`` (rad/s per joint; a view of the
        controller's speed limits in force, read at every solve): a capped rejoin's cap
        (:meth:`~sracomp.compensation.controller.CompensationController.cap_speed`) is then a
        constraint of Pink's QP. Clamped afterwards instead, Pink's answer — which closes the
        whole error in one step — is cut joint by joint, its direction turned (an orientation
        error of 0.22 rad in a 1 s gap's rejoin), and what it left was closed at speed once
        the cap rose."""
        self._velocity.velocity_limit = speed

    def reset(self) -> None:
        """The posture target is taken again at the next step."""
        self._posture_set = False

    def __repr__(self) -> str:
        cost = self.frame_task.cost
        return (
            f"PinkSolver(solver={self.solver!r}, position_cost={cost[:3].tolist()}, "
            f"orientation_cost={cost[3:].tolist()})"
        )

    def solve(self, task: np.record) -> FloatArray:
        """Joint velocities (rad/s) from Pink's solve_ik."""
        pin = self._pin
        config = self._configuration_cls(self.model, self.data, task.q, copy_data=False)
        if not self._posture_set:
            ref = task.q_ref if task.q_ref.size else task.q
            self.posture_task.set_target(np.array(ref))
            self._posture_set = True
        rot = self._r_root_b @ task.target_rot
        pos = self._r_root_b @ task.target_p + self._p_root_b
        self.frame_task.set_target(pin.SE3(rot, pos))
        return self._solve_ik(
            config,
            [self.frame_task, self.posture_task],
            float(task.dt),
            solver=self.solver,
            limits=self.limits,
            safety_break=False,
        )

"""What stays the same across a session's runs: the arm, its mount, the working posture and the
base controller config (:class:`Setup`), the one record every front end builds."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

from sracomp.compensation.controller import ControllerConfig
from sracomp.errors import RobotModelError
from sracomp.io.posture_cache import working_posture
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.kinematics.posture import PostureReport, posture_report
from sracomp.kinematics.reach import ReachReport, ReachShell
from sracomp.spatial import FloatArray


@dataclass(frozen=True)
class Setup:
    """What stays the same across runs: the arm, its mount, q0 and the base controller config.

    ``pinned``: the controller options the user set explicitly (a config file's keys); they
    win over a method's defaults.
    """

    arm: ArmModel
    mount: Mount
    q0: FloatArray
    controller: ControllerConfig = ControllerConfig()
    pinned: frozenset[str] = frozenset()
    posture: PostureReport | None = None  # how well q0 suits compensation

    @classmethod
    def create(
        cls,
        arm: ArmModel,
        mount: Mount,
        q0: FloatArray | None = None,
        controller: ControllerConfig | None = None,
        pinned: frozenset[str] = frozenset(),
        *,
        target: FloatArray | None = None,
        progress: Callable[[str], None] | None = None,
    ) -> Setup:
        """Setup with q0 from the (cached) working-posture search for ``target`` (m, Σ_H;
        default in front of the chest) unless given.

        Raises:
            RobotModelError: an arm with fewer than 3 joints (the EE position has 3 DoF).
        """
        if arm.n < 3:
            raise RobotModelError(
                f"arm {arm.name!r} has {arm.n} movable joint(s) between its base and EE "
                "frames; holding the EE position still needs at least 3"
            )
        if q0 is None:
            posture = working_posture(arm, mount, target, progress=progress)
            q0 = posture.q
        else:
            posture = posture_report(arm, mount, q0, target)
        return cls(arm, mount, q0, controller or ControllerConfig(), pinned, posture)

    @functools.cached_property
    def reach_shell(self) -> ReachShell:
        """The arm's workspace shell around its shoulder at q0 (computed once)."""
        return ReachShell.of(self.arm, self.q0)

    @functools.cached_property
    def reach_memo(self) -> dict[tuple, ReachReport]:
        """Reach reports by motion and homing instant: every method run on one motion homes
        at the same instant on the same true pose, so the pose IK runs once for all of them."""
        return {}

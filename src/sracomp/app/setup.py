"""What stays the same across a session's runs: the arm, its mount, the working posture and the
base controller config (:class:`Setup`), the one record every front end builds."""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sracomp.app.options import RobotOptions, float_list
from sracomp.body.arm_shape import ArmLink, arm_links
from sracomp.body.keep_clear import KeepClear, mount_clearance
from sracomp.compensation.controller import ControllerConfig
from sracomp.errors import ConfigError, RobotModelError
from sracomp.io.configfile import load_toml, table_keys
from sracomp.io.posture_cache import working_posture
from sracomp.kinematics.arm import BUILTIN_ARMS, ArmModel
from sracomp.kinematics.mount import Mount, MountConfig
from sracomp.kinematics.posture import TORSO_BOX, PostureReport, posture_report, torso_contains
from sracomp.kinematics.reach import ReachReport, ReachShell
from sracomp.sim.conditions import Conditions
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
    #: with keep_clear: the body and links the controller keeps clear of (None: the standard
    #: wearer's, :meth:`~sracomp.body.keep_clear.KeepClear.standard`)
    body: KeepClear | None = None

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
        clearance: float = 0.0,
        rotation: float = 0.0,
    ) -> Setup:
        """Setup with q0 from the (cached) working-posture search for ``target`` (m, Σ_H;
        default in front of the chest) unless given; ``clearance`` (m) > 0: the search keeps
        the arm that far from the wearer (:func:`~sracomp.io.posture_cache.working_posture`);
        ``rotation`` (rad) > 0: it covers the torso turning that much too.

        Raises:
            RobotModelError: an arm with fewer than 3 joints (the EE position has 3 DoF).
        """
        if arm.n < 3:
            raise RobotModelError(
                f"arm {arm.name!r} has {arm.n} movable joint(s) between its base and EE "
                "frames; holding the EE position still needs at least 3"
            )
        if q0 is None:
            posture = working_posture(arm, mount, target, progress=progress,
                                      clearance=clearance, rotation=rotation)  # fmt: skip
            q0 = posture.q
        else:
            posture = posture_report(arm, mount, q0, target)
        return cls(arm, mount, q0, controller or ControllerConfig(), pinned, posture)

    @functools.cached_property
    def arm_links(self) -> list[ArmLink]:
        """The arm's links as capsules' segments, marked mount-placed (computed once)."""
        return arm_links(self.arm)

    @functools.cached_property
    def reach_shell(self) -> ReachShell:
        """The arm's workspace shell around its shoulder at q0 (computed once)."""
        return ReachShell.of(self.arm, self.q0)

    @functools.cached_property
    def reach_memo(self) -> dict[tuple, ReachReport]:
        """Reach reports by motion and homing instant: every method run on one motion homes
        at the same instant on the same true pose, so the pose IK runs once for all of them."""
        return {}


#: The tables a ``--config`` file may hold (the builder reads ``[controller]`` and ``[mount]``;
#: the simulation commands also ``[conditions]``).
CONFIG_TABLES = {"controller": ControllerConfig, "conditions": Conditions, "mount": MountConfig}


def config_mount(path: str, default: Mount) -> Mount:
    """The ``[mount]`` of config file ``path`` (a calibration), else ``default``."""
    if not path:
        return default
    table = load_toml(path, CONFIG_TABLES).get("mount")
    return default if table is None else table.mount()


def mount_of(options: RobotOptions) -> Mount:
    """The mount of ``options``: the shoulder preset, replaced by the config file's
    ``[mount]`` table, shifted by ``mount_offset`` (m, in Σ_H)."""
    offset = float_list(options.mount_offset, 3, "--mount-offset") if options.mount_offset else 0
    mount = config_mount(options.config, Mount.preset(options.mount))
    return Mount(mount.p_hb + np.asarray(offset, dtype=np.float64), mount.r_hb, mount.side)


def controller_of(options: RobotOptions) -> tuple[ControllerConfig, frozenset[str]]:
    """The config file's ``[controller]`` (else the defaults) and the keys it sets (they win
    over a method's own settings)."""
    if not options.config:
        return ControllerConfig(), frozenset()
    table = load_toml(options.config, CONFIG_TABLES).get("controller", ControllerConfig())
    return table, table_keys(options.config, "controller")


def arm_of(options: RobotOptions, say: Callable[[str], None]) -> ArmModel:
    """The arm of ``options`` with its ``velocity_limit`` (never above the URDF's unless
    ``allow_above_urdf``); ``say`` is told the loader's notes."""
    arm = ArmModel.load(options.robot, options.base_frame or None, options.ee_frame or None)
    for note in arm.notes:  # e.g. the gripper joints it locked
        say(f"note: {note}")
    if not options.velocity_limit:
        return arm
    values = float_list(options.velocity_limit, None, "--velocity-limit")
    urdf = arm.limits.velocity
    limited = arm.with_limits(velocity=float(values[0]) if values.size == 1 else values)
    above = limited.limits.velocity > urdf + 1e-12
    if np.any(above) and not options.allow_above_urdf:
        j = int(np.argmax(above))
        raise ConfigError(
            f"--velocity-limit {options.velocity_limit} exceeds the URDF's limit of joint "
            f"{arm.joint_names[j]} ({urdf[j]:g} rad/s); the arm's own limits are the most "
            "it may be commanded (--allow-above-urdf if you know the drive allows more)"
        )
    return limited


def _one_value(text: str, flag: str, high: float, unit: str) -> float:
    """The single number of option ``flag`` as typed (0 when unset), within 0–``high``."""
    if not text:
        return 0.0
    value = float(float_list(text, 1, flag)[0])
    if not 0.0 <= value <= high:
        raise ConfigError(f"{flag} must be between 0 and {high:g} {unit}, got {value:g}")
    return value


#: The clearance (m) kept from the wearer unless ``--clearance`` says otherwise: the issue's
#: 8 cm for the posture search, above the dampers' safety distance d_s (5 cm, which the
#: controller holds). The Gen3 lite keeps 59 mm of it over the ±10 cm excursion (docs/body.md).
DEFAULT_CLEARANCE = 0.08


def clearance_of(options: RobotOptions) -> float:
    """The working posture's clearance from the wearer (m; ``--clearance`` unset:
    :data:`DEFAULT_CLEARANCE`; 0: none searched and no keep_clear)."""
    if not options.clearance.strip():
        return DEFAULT_CLEARANCE
    return _one_value(options.clearance, "--clearance", 0.3, "m")


def _known_mount(options: RobotOptions, mount: Mount) -> bool:
    """A built-in arm on its plain shoulder preset with the default clearance: its posture's
    and its mount's clearance are the documented ones (docs/body.md, ``sracomp posture``),
    not said at every run."""
    preset = Mount.preset(options.mount)
    return (not options.clearance.strip() and options.robot in BUILTIN_ARMS
            and np.array_equal(mount.p_hb, preset.p_hb)
            and np.array_equal(mount.r_hb, preset.r_hb))  # fmt: skip


def rotation_of(options: RobotOptions) -> float:
    """The working posture's rotation excursion (rad; 0: translations only)."""
    return math.radians(_one_value(options.posture_rotation, "--posture-rotation", 45.0, "deg"))


def target_of(options: RobotOptions) -> FloatArray | None:
    """The EE working target (m, Σ_H), refused inside the wearer's torso; None: the default."""
    if not options.target:
        return None
    target = float_list(options.target, 3, "--target")
    if torso_contains(target):
        raise ConfigError(
            f"--target {options.target} lies inside the wearer's torso (x {TORSO_BOX[0]}, y "
            f"{TORSO_BOX[1]}, z {TORSO_BOX[2]} m in the T8 frame): the EE would be held in "
            "the body; give a point in front of the chest"
        )
    return target


def build_setup(
    options: RobotOptions,
    controller: ControllerConfig | None = None,
    say: Callable[[str], None] | None = None,
    *,
    warm: bool = True,
    explain: bool = False,
) -> Setup:
    """The one builder of every front end: arm, mount, working posture and base controller
    config from ``options`` (``controller``: already loaded, e.g. with the CLI's condition
    sets; default: the config file's ``[controller]``). ``say`` (default: stderr) is told of a
    posture search, a poorly conditioned posture and the kernels' compilation (``warm``:
    compile them for this arm if numba's cache does not hold them,
    :func:`sracomp.app.warm.warm_kernels`); the built-in arms' documented posture note and
    mount clearance only when ``explain`` (``sracomp posture``) or asked for with
    ``--clearance``. Raises SracompError (one line, naming the option).
    """
    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
    arm = arm_of(options, say)
    mount = mount_of(options)
    q0 = None
    if options.q0:
        q0 = float_list(options.q0, arm.n, "--q0")
        if not arm.limits.within(q0):
            raise ConfigError("--q0 lies outside the arm's joint limits")
    base, pinned = controller_of(options)
    config = controller or base
    clearance = clearance_of(options)
    if clearance > 0.0 and "keep_clear" not in pinned:  # the controller keeps clear too
        config = dataclasses.replace(config, keep_clear=True)
    setup = Setup.create(arm, mount, q0, config, pinned, target=target_of(options),
                         progress=say, clearance=clearance,
                         rotation=rotation_of(options))  # fmt: skip
    known = _known_mount(options, mount) and not explain
    if setup.posture is not None and setup.posture.note and not known:  # another target, …
        say(f"note: {setup.posture.note}")
    warning = setup.posture.warning() if setup.posture is not None else None
    if warning:
        say(warning)
    if setup.controller.keep_clear:  # a posture inside d_s: the dampers take the arm out first
        start = KeepClear.standard(arm, mount, clearance).smallest(setup.q0)
        near = setup.controller.body_safety_distance
        if start < near:
            say(f"warning: at its working posture {arm.name}'s links are {1000 * start:.0f} mm "
                f"from the wearer, inside keep_clear's safety distance {near:g} m: the dampers "
                "move them out first, whatever that costs the EE (docs/body.md); give "
                "--target or another mount, or --clearance 0")
    if clearance > 0.0 and not known:
        placed, link, part = mount_clearance(arm, mount, setup.q0)
        if placed < clearance:
            say(f"warning: the mount itself puts link {link} {1000 * placed:.0f} mm from the "
                f"wearer's {part}, inside --clearance {clearance:g} m: no posture or command "
                "moves it (docs/body.md); move the mount away from the head if you can")
    if warm:  # the first run after an install compiles the step's kernels: on two cores, said
        from sracomp.app.pool import default_workers
        from sracomp.app.warm import warm_kernels

        warm_kernels(setup.arm, say, min(2, default_workers()))
    return setup

"""Options and helpers shared by the CLI commands."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import NoReturn

import numpy as np

from sracomp.app.setup import Setup
from sracomp.compensation.controller import ControllerConfig
from sracomp.compensation.methods import METHOD_SPECS
from sracomp.config import format_value
from sracomp.errors import ConfigError, UnknownNameError
from sracomp.io.configfile import load_toml, table_keys
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount, MountConfig
from sracomp.kinematics.posture import TORSO_BOX, torso_contains
from sracomp.sim.conditions import CONDITIONS, Conditions


class DefaultsFormatter(argparse.HelpFormatter):
    """Help that ends every option with its default, ``(default: X)``, in one style and from
    the parser's own default (which the config options take from their dataclass fields)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or default in (None, False, argparse.SUPPRESS)
            or isinstance(action, argparse._HelpAction)
        ):
            return text
        shown = format_value(default).strip('"')
        return f"{text} (default: {shown.replace('%', '%%')})"


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (exit code 2), with
    defaults shown by :class:`DefaultsFormatter`."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", DefaultsFormatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> NoReturn:
        """Print ``sracomp: error: message`` and exit 2."""
        sys.stderr.write(f"{self.prog}: error: {message} (see {self.prog} --help)\n")
        sys.exit(2)


#: Options whose value is a comma-separated list of numbers, which may start with "-".
NUMBER_LIST_OPTIONS = ("--q0", "--mount-offset", "--target", "--velocity-limit")


def join_negative_values(argv: list[str]) -> list[str]:
    """``--q0 -0.19,0.2`` → ``--q0=-0.19,0.2``: argparse takes a value starting with "-" for an
    option unless it is one plain negative number; a list of numbers is not."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if arg in NUMBER_LIST_OPTIONS and nxt.startswith("-") and nxt[1:2] in "0123456789.":
            out.append(f"{arg}={nxt}")
            i += 2
            continue
        out.append(arg)
        i += 1
    return out


def announce_if_slow(
    say: Callable[[str], None], message: str, work: Callable[[], object], after: float = 0.5
) -> None:
    """Run ``work()``; if it takes longer than ``after`` seconds, ``say(message)`` meanwhile
    (a set-up step the user would otherwise wait through without a word)."""
    import threading

    timer = threading.Timer(after, say, args=(message,))
    timer.daemon = True
    timer.start()
    try:
        work()
    finally:
        timer.cancel()


def seed(text: str) -> int:
    """An argparse type: a noise seed, an integer ≥ 0 (NumPy refuses negative seeds)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, not {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, not {value}")
    return value


def csv_list(text: str) -> list[str]:
    """``"a,b , c"`` → ``["a", "b", "c"]`` (empty items dropped)."""
    return [item.strip() for item in text.split(",") if item.strip()]


def float_list(text: str, n: int | None = None, label: str = "value") -> np.ndarray:
    """Comma-separated floats, optionally exactly ``n`` of them."""
    try:
        values = np.array([float(x) for x in csv_list(text)])
    except ValueError:
        raise ConfigError(f"{label} must be comma-separated numbers, got {text!r}") from None
    if n is not None and values.shape != (n,):
        raise ConfigError(f"{label} needs {n} comma-separated numbers, got {text!r}")
    if not np.all(np.isfinite(values)):
        raise ConfigError(f"{label} must be finite, got {text!r}")
    return values


def add_robot_options(p: argparse.ArgumentParser) -> None:
    """--robot, --base-frame, --ee-frame, --mount, --mount-offset, --velocity-limit, --q0,
    --config."""
    g = p.add_argument_group("arm and mount")
    g.add_argument(
        "--robot",
        default="gen3lite",
        help="built-in arm (gen3lite, panda) or a URDF path",
    )
    g.add_argument("--base-frame", help="URDF link used as the arm base frame Σ_B")
    g.add_argument("--ee-frame", help="URDF link used as the end-effector frame Σ_E")
    g.add_argument(
        "--mount",
        choices=("right", "left"),
        default="right",
        help="shoulder the arm is worn on",
    )
    g.add_argument(
        "--mount-offset",
        metavar="DX,DY,DZ",
        help="shift of the arm base from the shoulder preset, in the torso frame (m)",
    )
    g.add_argument(
        "--velocity-limit",
        metavar="V[,V...]",
        help="joint speed limit(s) in rad/s replacing the URDF's (one for all, or one per joint)",
    )
    g.add_argument(
        "--allow-above-urdf",
        action="store_true",
        help="let --velocity-limit exceed the URDF's joint speed limits (refused otherwise)",
    )
    g.add_argument(
        "--target",
        metavar="X,Y,Z",
        help="EE working target in the torso frame (m; default: 0.40 m in front of the chest, "
        "half-way to the midline)",
    )
    g.add_argument(
        "--q0",
        metavar="Q1,Q2,...",
        help="working configuration (rad) (default: searched for the arm, mount and target)",
    )
    g.add_argument(
        "--config",
        metavar="FILE.toml",
        help="TOML file with [controller], [conditions] and/or [mount] tables (sracomp "
        "calibrate writes [mount]: it replaces --mount)",
    )


def add_engine_options(p: argparse.ArgumentParser, *, several: bool = False) -> None:
    """--engine, --physics-rate, --servo (and, for single runs, --video, --view)."""
    g = p.add_argument_group("physics (--engine mujoco)")
    g.add_argument(
        "--engine",
        default="kinematic",
        help="kinematic or mujoco" + (" (comma-separated: side by side)" if several else ""),
    )
    g.add_argument(
        "--physics-rate",
        type=float,
        default=1000.0,
        help="MuJoCo physics rate in Hz",
    )
    g.add_argument(
        "--servo",
        choices=("realistic", "model", "stiff"),
        default="realistic",
        help="joint drive of the velocity mode: realistic (8/40 Hz loops, decentralised), "
        "model (the same with the set-point's inertia feed-forward), stiff (40/200 Hz)",
    )
    if not several:
        g.add_argument(
            "--video",
            metavar="OUT.mp4",
            help="render the MuJoCo run offscreen (side and front views) to MP4/GIF",
        )
        g.add_argument(
            "--video-still",
            type=float,
            metavar="SECONDS",
            help="with --video: also save the frame at this time as a PNG beside the video",
        )
        g.add_argument(
            "--view",
            action="store_true",
            help="show the MuJoCo run in the interactive viewer (needs a display)",
        )


def physics_options(args: argparse.Namespace) -> object:
    """PhysicsOptions from the command line (validated)."""
    from sracomp.evaluation.experiments import PhysicsOptions

    if not 60.0 <= args.physics_rate <= 20000.0:
        raise ConfigError("--physics-rate must be between 60 and 20000 Hz")
    video = None
    if getattr(args, "video", None):
        from sracomp.sim.mujoco_sim import VideoOptions

        if not args.video.lower().endswith((".mp4", ".gif")):
            raise ConfigError("--video must name a .mp4 or .gif file")
        video = VideoOptions(args.video, still_at=getattr(args, "video_still", None))
    return PhysicsOptions(args.physics_rate, args.servo, video, getattr(args, "view", False))


def engines(args: argparse.Namespace) -> list[str]:
    """The engine names given with --engine (validated; mujoco importable)."""
    names = csv_list(args.engine)
    for name in names:
        if name not in ("kinematic", "mujoco"):
            raise UnknownNameError("engine", name, ["kinematic", "mujoco"])
        if name == "mujoco":
            from sracomp.sim.mujoco_sim import import_mujoco

            import_mujoco()  # a clear error when missing; headless EGL when no display
    if not names:
        raise ConfigError("--engine needs a name")
    return names


def method_help(live: bool = False) -> str:
    """Help text of --method: every method name (the oracle only offline), default rjm."""
    names = [m for m, spec in METHOD_SPECS.items() if not (live and spec.oracle)]
    return f"{', '.join(names)} (sracomp info describes them)"


#: The tables a ``--config`` file may hold.
CONFIG_TABLES = {"controller": ControllerConfig, "conditions": Conditions, "mount": MountConfig}


def config_mount(path: str | None, default: Mount) -> Mount:
    """The ``[mount]`` of config file ``path`` (a calibration), else ``default``."""
    if not path:
        return default
    table = load_toml(path, CONFIG_TABLES).get("mount")
    return default if table is None else table.mount()


def mount_from_args(args: argparse.Namespace) -> Mount:
    """The mount of --mount, replaced by a --config file's [mount] table, shifted by
    --mount-offset (m, in Σ_H)."""
    offset = float_list(args.mount_offset, 3, "--mount-offset") if args.mount_offset else (0, 0, 0)
    mount = config_mount(args.config, Mount.preset(args.mount))
    return Mount(mount.p_hb + np.asarray(offset, dtype=np.float64), mount.r_hb, mount.side)


def load_config(args: argparse.Namespace) -> tuple[ControllerConfig, dict[str, Conditions]]:
    """The controller config and the condition sets (built-in plus the file's custom one)."""
    conditions = dict(CONDITIONS)
    if not args.config:
        return ControllerConfig(), conditions
    loaded = load_toml(args.config, CONFIG_TABLES)
    custom = loaded.get("conditions")
    if custom is not None:
        if custom.name in CONDITIONS:
            raise ConfigError(
                f"{args.config}: [conditions] name {custom.name!r} is a built-in condition set's; "
                "give your set a name of its own"
            )
        asked = csv_list(getattr(args, "conditions", "") or "")
        if asked and custom.name not in asked:
            raise ConfigError(
                f"{args.config} defines the condition set {custom.name!r}, but --conditions asks "
                f"for {', '.join(asked)}: add {custom.name} to --conditions to use it (a table "
                "never changes a built-in set)"
            )
        conditions[custom.name] = custom
    return loaded.get("controller", ControllerConfig()), conditions


def add_jobs_option(p: argparse.ArgumentParser) -> None:
    """``--jobs N``: worker processes for a batch (default: every core this process may use)."""
    from sracomp.app.pool import default_workers

    p.add_argument(
        "--jobs",
        type=int,
        default=default_workers(),
        metavar="N",
        help="worker processes on this machine (default: every core; the results do not "
        "depend on it)",
    )


def check_jobs(jobs: int) -> None:
    """One-line ConfigError unless ``jobs`` ≥ 1."""
    if jobs < 1:
        raise ConfigError(f"--jobs must be >= 1, got {jobs}")


def build_setup(
    args: argparse.Namespace,
    controller: ControllerConfig,
    say: Callable[[str], None] | None = None,
    *,
    warm: bool = True,
) -> Setup:
    """Arm, mount and q0 from the command line; ``say`` (default: stderr) is told of a posture
    search, of a poorly conditioned posture and of the kernels' compilation (``warm``: compile
    them for this arm if numba's cache does not hold them, :func:`sracomp.app.warm.
    warm_kernels`)."""
    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
    vel = None
    if args.velocity_limit:
        values = float_list(args.velocity_limit, None, "--velocity-limit")
        vel = float(values[0]) if values.size == 1 else values
    arm = ArmModel.load(args.robot, args.base_frame, args.ee_frame)
    for note in arm.notes:  # e.g. the gripper joints it locked
        say(f"note: {note}")
    if vel is not None:
        urdf = arm.limits.velocity
        limited = arm.with_limits(velocity=vel)  # checks the count and the signs
        above = limited.limits.velocity > urdf + 1e-12
        if np.any(above) and not getattr(args, "allow_above_urdf", False):
            j = int(np.argmax(above))
            raise ConfigError(
                f"--velocity-limit {args.velocity_limit} exceeds the URDF's limit of joint "
                f"{arm.joint_names[j]} ({urdf[j]:g} rad/s); the arm's own limits are the most "
                "it may be commanded (--allow-above-urdf if you know the drive allows more)"
            )
        arm = limited
    mount = mount_from_args(args)
    q0 = None
    if args.q0:
        q0 = float_list(args.q0, arm.n, "--q0")
        if not arm.limits.within(q0):
            raise ConfigError("--q0 lies outside the arm's joint limits")
    target = float_list(args.target, 3, "--target") if getattr(args, "target", None) else None
    if target is not None and torso_contains(target):
        raise ConfigError(
            f"--target {args.target} lies inside the wearer's torso (x {TORSO_BOX[0]}, y "
            f"{TORSO_BOX[1]}, z {TORSO_BOX[2]} m in the T8 frame): the EE would be held in "
            "the body; give a point in front of the chest"
        )
    pinned = table_keys(args.config, "controller") if args.config else frozenset()
    setup = Setup.create(arm, mount, q0, controller, pinned, target=target, progress=say)
    if setup.posture is not None and setup.posture.note:  # another target, a smaller margin
        say(f"note: {setup.posture.note}")
    warning = setup.posture.warning() if setup.posture is not None else None
    if warning:
        say(warning)
    if warm:  # the first run after an install compiles the step's kernels: on two cores, said
        from sracomp.app.pool import default_workers
        from sracomp.app.warm import warm_kernels

        warm_kernels(setup.arm, say, min(2, default_workers()))
    return setup


def pick_conditions(name: str, known: dict[str, Conditions]) -> Conditions:
    """A condition set by name among the built-in and the config file's."""
    if name not in known:
        raise UnknownNameError("condition set", name, list(known))
    return known[name]

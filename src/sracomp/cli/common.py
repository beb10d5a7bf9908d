"""Options and helpers shared by the CLI commands."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import NoReturn

from sracomp.app import setup as app_setup
from sracomp.app.options import RobotOptions, add_robot_arguments, csv_list
from sracomp.app.setup import CONFIG_TABLES, Setup, mount_of
from sracomp.compensation.controller import ControllerConfig
from sracomp.compensation.methods import METHOD_SPECS
from sracomp.config import format_value
from sracomp.errors import ConfigError, UnknownNameError
from sracomp.io.configfile import load_toml
from sracomp.kinematics.mount import Mount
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


def add_robot_options(p: argparse.ArgumentParser) -> None:
    """--robot, --base-frame, --ee-frame, --mount, --mount-offset, --velocity-limit,
    --allow-above-urdf, --target, --q0, --config (:class:`~sracomp.app.options.RobotOptions`:
    the same options every ROS node and driver takes)."""
    add_robot_arguments(p)


def add_single_run_options(p: argparse.ArgumentParser, out: str) -> None:
    """What a single run writes and how (``simulate``, ``replay``): --out (default ``out``),
    --seed, --no-figure, then the robot and engine options."""
    p.add_argument("--out", default=out, help="output folder")
    p.add_argument("--seed", type=seed, default=0, help="sensor noise seed")
    p.add_argument("--no-figure", action="store_true", help="skip figure.png")
    add_robot_options(p)
    add_engine_options(p)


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
    g.add_argument(
        "--contacts",
        choices=("on", "off"),
        default="on",
        help="contacts between the arm's links and the wearer (on: they touch and push, and "
        "metrics.json counts them; off: the arm passes through, as before issue 37)",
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
    return PhysicsOptions(args.physics_rate, args.servo, video, getattr(args, "view", False),
                          args.contacts == "on")  # fmt: skip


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


def mount_from_args(args: argparse.Namespace) -> Mount:
    """The mount of the command line's robot options (:func:`sracomp.app.setup.mount_of`)."""
    return mount_of(RobotOptions.from_namespace(args))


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
    explain: bool = False,
) -> Setup:
    """The command line's arm, mount and posture: :func:`sracomp.app.setup.build_setup` of its
    robot options."""
    return app_setup.build_setup(RobotOptions.from_namespace(args), controller, say, warm=warm,
                                 explain=explain)  # fmt: skip


def pick_conditions(name: str, known: dict[str, Conditions]) -> Conditions:
    """A condition set by name among the built-in and the config file's."""
    if name not in known:
        raise UnknownNameError("condition set", name, list(known))
    return known[name]

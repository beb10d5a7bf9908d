"""Options and helpers shared by the CLI commands."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

import numpy as np

from sracomp.compensation.controller import ControllerConfig
from sracomp.errors import ConfigError, UnknownNameError
from sracomp.evaluation.experiments import METHOD_SPECS, Setup
from sracomp.io.configfile import load_toml, table_keys
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.sim.conditions import CONDITIONS, Conditions


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (exit code 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``sracomp: error: message`` and exit 2."""
        sys.stderr.write(f"{self.prog}: error: {message} (see {self.prog} --help)\n")
        sys.exit(2)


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
        help="built-in arm (gen3lite, panda) or a URDF path (default: gen3lite)",
    )
    g.add_argument("--base-frame", help="URDF link used as the arm base frame Σ_B")
    g.add_argument("--ee-frame", help="URDF link used as the end-effector frame Σ_E")
    g.add_argument(
        "--mount",
        choices=("right", "left"),
        default="right",
        help="shoulder the arm is worn on (default: right)",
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
        "--q0",
        metavar="Q1,Q2,...",
        help="working configuration (rad); default: computed for the arm and mount",
    )
    g.add_argument(
        "--config",
        metavar="FILE.toml",
        help="TOML file with [controller] and/or [conditions] tables",
    )


def add_engine_options(p: argparse.ArgumentParser, *, several: bool = False) -> None:
    """--engine, --physics-rate, --servo (and, for single runs, --video, --view)."""
    g = p.add_argument_group("physics (--engine mujoco)")
    g.add_argument(
        "--engine",
        default="kinematic",
        help="kinematic or mujoco"
        + (" (comma-separated: side by side)" if several else "")
        + " (default: kinematic)",
    )
    g.add_argument(
        "--physics-rate",
        type=float,
        default=1000.0,
        help="MuJoCo physics rate in Hz (default 1000)",
    )
    g.add_argument(
        "--servo",
        choices=("realistic", "stiff"),
        default="realistic",
        help="joint servo model of the velocity mode (default realistic)",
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
    return f"{', '.join(names)} (default rjm; sracomp info describes them)"


def load_config(args: argparse.Namespace) -> tuple[ControllerConfig, dict[str, Conditions]]:
    """The controller config and the condition sets (built-in plus the file's custom one)."""
    conditions = dict(CONDITIONS)
    if not args.config:
        return ControllerConfig(), conditions
    loaded = load_toml(args.config, {"controller": ControllerConfig, "conditions": Conditions})
    custom = loaded.get("conditions")
    if custom is not None:
        conditions[custom.name] = custom
    return loaded.get("controller", ControllerConfig()), conditions


def build_setup(args: argparse.Namespace, controller: ControllerConfig) -> Setup:
    """Arm, mount and q0 from the command line."""
    vel = None
    if args.velocity_limit:
        values = float_list(args.velocity_limit, None, "--velocity-limit")
        vel = float(values[0]) if values.size == 1 else values
    arm = ArmModel.load(args.robot, args.base_frame, args.ee_frame, velocity_limit=vel)
    offset = float_list(args.mount_offset, 3, "--mount-offset") if args.mount_offset else (0, 0, 0)
    mount = Mount.preset(args.mount, offset)
    q0 = None
    if args.q0:
        q0 = float_list(args.q0, arm.n, "--q0")
        if not arm.limits.within(q0):
            raise ConfigError("--q0 lies outside the arm's joint limits")
    pinned = table_keys(args.config, "controller") if args.config else frozenset()
    return Setup.create(arm, mount, q0, controller, pinned)


def pick_conditions(name: str, known: dict[str, Conditions]) -> Conditions:
    """A condition set by name among the built-in and the config file's."""
    if name not in known:
        raise UnknownNameError("condition set", name, list(known))
    return known[name]

"""The arm, its mount and its working posture as a user gives them, declared once for every
front end: ``sracomp`` commands take them as options (:func:`add_robot_arguments`), the ROS 1
and ROS 2 nodes and simulated drivers as parameters of the same names
(:func:`robot_defaults`), and :func:`sracomp.app.setup.build_setup` turns them into the arm,
mount, posture and controller every one of them runs.

Lists are kept as the user typed them (``"0.1,0.2,0.3"``; ``""`` for unset: a ROS parameter
has no None) and read by :func:`float_list` when the arm is built.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from sracomp.config import check_options, option
from sracomp.errors import ConfigError

#: The shoulders a mount preset exists for.
MOUNT_SIDES = ("right", "left")


@dataclass(frozen=True)
class RobotOptions:
    """Which arm, worn where, held at which posture (strings as typed; ``""``: the default)."""

    robot: str = option("gen3lite", "", "built-in arm (gen3lite, panda) or a URDF path")
    base_frame: str = option("", "", "URDF link used as the arm base frame Σ_B")
    ee_frame: str = option("", "", "URDF link used as the end-effector frame Σ_E")
    mount: str = option("right", "", "shoulder the arm is worn on", choices=MOUNT_SIDES)
    mount_offset: str = option(
        "", "DX,DY,DZ", "shift of the arm base from the shoulder preset, in the torso frame (m)"
    )
    velocity_limit: str = option(
        "", "V[,V...]",
        "joint speed limit(s) in rad/s replacing the URDF's (one for all, or one per joint)",
    )  # fmt: skip
    allow_above_urdf: bool = option(
        False, "", "let --velocity-limit exceed the URDF's joint speed limits (refused otherwise)"
    )
    target: str = option(
        "", "X,Y,Z",
        "EE working target in the torso frame (m; default: 0.40 m in front of the chest, "
        "half-way to the midline)",
    )  # fmt: skip
    q0: str = option(
        "", "Q1,Q2,...",
        "working configuration (rad) (default: searched for the arm, mount and target)",
    )  # fmt: skip
    clearance: str = option(
        "", "M",
        "search the working posture with the links the joints move this far from a 1.75 m "
        "standard wearer's head sweep, neck, trunk and shoulder support, and keep them clear "
        "while compensating (keep_clear; m; default: 0.08; 0: neither, the paper's arm)",
    )  # fmt: skip
    posture_rotation: str = option(
        "", "DEG",
        "search the working posture for the torso turning this much about each axis too, the "
        "EE's whole pose held (its orientation's conditioning scored as the position's; deg; "
        "default: translations only)",
    )  # fmt: skip
    config: str = option(
        "", "FILE.toml",
        "TOML file with [controller], [conditions] and/or [mount] tables (sracomp calibrate "
        "writes [mount]: it replaces --mount)",
    )  # fmt: skip

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            kind, word = (bool, "true/false") if f.type in ("bool", bool) else (str, "string")
            if not isinstance(value, kind):
                raise ConfigError(f"{f.name} must be a {word}, not {value!r}")
        check_options(self)
        if self.mount_offset:
            float_list(self.mount_offset, 3, "--mount-offset")
        if self.target:
            float_list(self.target, 3, "--target")
        for name in ("velocity_limit", "q0"):  # their counts are the arm's: checked when built
            if getattr(self, name):
                float_list(getattr(self, name), None, f"--{name.replace('_', '-')}")

    @classmethod
    def from_namespace(cls, args: argparse.Namespace) -> RobotOptions:
        """The options of parsed command-line arguments or ROS parameters (a missing or None
        attribute keeps the default)."""
        given = {}
        for f in dataclasses.fields(cls):
            value = getattr(args, f.name, None)
            if value is not None:
                given[f.name] = value
        return cls(**given)


def robot_defaults() -> dict[str, Any]:
    """``{name: default}`` of every robot option: the ROS parameters' names and types."""
    return {f.name: f.default for f in dataclasses.fields(RobotOptions)}


def option_help(cls: type) -> dict[str, str]:
    """``{name: help}`` of the options of dataclass ``cls``."""
    return {f.name: f.metadata.get("help", "") for f in dataclasses.fields(cls)}


def add_robot_arguments(p: argparse.ArgumentParser) -> None:
    """The robot options as ``--robot``, ``--base-frame``, … (from :class:`RobotOptions`)."""
    g = p.add_argument_group("arm and mount")
    for f in dataclasses.fields(RobotOptions):
        flag = f"--{f.name.replace('_', '-')}"
        help_text, metavar = f.metadata["help"], f.metadata["unit"] or None
        if isinstance(f.default, bool):
            g.add_argument(flag, action="store_true", help=help_text)
        elif f.metadata.get("choices"):
            g.add_argument(flag, choices=f.metadata["choices"], default=f.default, help=help_text)
        else:
            g.add_argument(flag, default=f.default or None, metavar=metavar, help=help_text)


def csv_list(text: str) -> list[str]:
    """``"a,b , c"`` → ``["a", "b", "c"]`` (empty items dropped)."""
    return [item.strip() for item in text.split(",") if item.strip()]


def float_list(text: str, n: int | None = None, label: str = "value") -> np.ndarray:
    """Comma-separated floats, optionally exactly ``n`` of them (finite)."""
    try:
        values = np.array([float(x) for x in csv_list(text)])
    except ValueError:
        raise ConfigError(f"{label} must be comma-separated numbers, got {text!r}") from None
    if n is not None and values.shape != (n,):
        raise ConfigError(f"{label} needs {n} comma-separated numbers, got {text!r}")
    if not np.all(np.isfinite(values)):
        raise ConfigError(f"{label} must be finite, got {text!r}")
    return values

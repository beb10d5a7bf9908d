"""Typed exceptions of sracomp.

Every error a user can cause (a bad file, an unknown name, an invalid parameter) is raised as a
subclass of :class:`SracompError`; the CLI prints its message as one line and exits with code 2.
Anything else escaping is a bug in sracomp.
"""

from __future__ import annotations


class SracompError(Exception):
    """Base class of every error sracomp raises on bad input."""


class ConfigError(SracompError):
    """A configuration value or key is invalid (unknown key, out of range, wrong type)."""


class RobotModelError(SracompError):
    """A robot description cannot be used (missing file, bad URDF, unknown frame, bad chain)."""


class TrajectoryError(SracompError):
    """A torso trajectory is invalid (non-finite values, time not strictly increasing, ...)."""


class UnknownNameError(SracompError):
    """A preset, method, condition set or similar name is not known."""

    def __init__(self, kind: str, name: str, known: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.known = tuple(known)
        super().__init__(f"unknown {kind} {name!r}; known: {', '.join(self.known)}")

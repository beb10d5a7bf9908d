"""Typed exceptions of sracomp.

Every error a user can cause (a bad file, an unknown name, an invalid parameter) is raised as a
subclass of :class:`SracompError`; the CLI prints its message as one line and exits with code 2.
Anything else escaping is a bug in sracomp.
"""

from __future__ import annotations

from collections.abc import Sequence

#: The longest error line printed or stored (characters): a message built from a hostile file
#: (a BVH with 10⁶ joints named in it) is cut there, saying how much was left out.
MAX_ERROR_CHARS = 600


#: The most names an error lists (a file's markers, joints, frames): the rest are counted.
MAX_LISTED = 40


def name_list(names: Sequence[str], limit: int = MAX_LISTED) -> str:
    """``names`` joined with commas, at most ``limit`` of them and then how many more."""
    shown = ", ".join(names[:limit])
    return shown + (f", … ({len(names) - limit} more)" if len(names) > limit else "")


def one_line(message: object, limit: int = MAX_ERROR_CHARS) -> str:
    """``message`` as one line (whitespace runs joined) of at most ``limit`` characters."""
    text = " ".join(str(message).split())
    if len(text) <= limit:
        return text
    return f"{text[: limit - 40].rstrip()} … ({len(text) - limit + 40} more characters)"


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

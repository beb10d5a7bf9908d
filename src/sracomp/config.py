"""Loading configuration dataclasses from plain mappings (TOML tables) with strict validation.

Every configurable object in sracomp is a frozen dataclass whose fields carry ``metadata`` with a
``unit`` and a ``help`` text (shown by ``sracomp config``), and whose ``__post_init__`` checks
ranges. :func:`from_mapping` builds one from a mapping, rejecting unknown keys and wrong types
with a :class:`~sracomp.errors.ConfigError` that names the key.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from sracomp.errors import ConfigError

T = TypeVar("T")


def option(default: Any, unit: str, help: str) -> Any:
    """A dataclass field with documentation metadata."""
    return dataclasses.field(default=default, metadata={"unit": unit, "help": help})


def _coerce(key: str, value: Any, hint: Any) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        errors = []
        for arg in typing.get_args(hint):
            try:
                return _coerce(key, value, arg)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(f"{key}: {value!r} does not fit {hint}")
    if hint is type(None):
        if value is None:
            return None
        raise ConfigError(f"{key}: expected nothing, got {value!r}")
    if hint is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(f"{key}: expected true/false, got {value!r}")
    if hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise ConfigError(f"{key}: expected a number, got {value!r}")
    if hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise ConfigError(f"{key}: expected an integer, got {value!r}")
    if hint is str:
        if isinstance(value, str):
            return value
        raise ConfigError(f"{key}: expected a string, got {value!r}")
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise ConfigError(f"{key}: expected a list of {len(args)} values, got {value!r}")
        return tuple(_coerce(key, v, a) for v, a in zip(value, args, strict=True))
    raise ConfigError(f"{key}: unsupported option type {hint}")


def from_mapping(cls: type[T], mapping: Mapping[str, Any], section: str = "") -> T:
    """Build dataclass ``cls`` from ``mapping``; unknown keys or wrong types raise ConfigError."""
    where = f"[{section}] " if section else ""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    renamed = getattr(cls, "RENAMED_KEYS", {})
    for old in sorted(set(mapping) & set(renamed)):
        raise ConfigError(f"{where}key {old} is now called {renamed[old]}")
    unknown = sorted(set(mapping) - names)
    if unknown:
        raise ConfigError(
            f"{where}unknown key{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; "
            f"known: {', '.join(sorted(names))}"
        )
    kwargs = {}
    for key, value in mapping.items():
        try:
            kwargs[key] = _coerce(key, value, hints[key])
        except ConfigError as exc:
            raise ConfigError(f"{where}{exc}") from None
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where}{exc}") from None


def format_value(value: Any) -> str:
    """A value as a user types it in a TOML file or on the command line: numbers to 6
    significant digits (1/60 → ``0.0166667``), ``true``/``false``, strings quoted, lists."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return str(value)


def describe(cls: type) -> list[tuple[str, str, str, str]]:
    """``(name, default, unit, help)`` of every option of dataclass ``cls``."""
    return [
        (f.name, format_value(f.default), f.metadata.get("unit", ""), f.metadata.get("help", ""))
        for f in dataclasses.fields(cls)
    ]


def field_default(cls: type, name: str) -> Any:
    """The declared default of option ``name`` of dataclass ``cls`` (the one source of it)."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            return f.default
    raise KeyError(name)

"""Loading configuration dataclasses from plain mappings (TOML tables) with strict validation.

Every configurable object in sracomp is a frozen dataclass whose fields carry ``metadata`` with a
``unit`` and a ``help`` text (shown by ``sracomp config``), and whose ``__post_init__`` checks
ranges. :func:`from_mapping` builds one from a mapping, rejecting unknown keys and wrong types
with a :class:`~sracomp.errors.ConfigError` that names the key.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from sracomp.errors import ConfigError

T = TypeVar("T")


def option(
    default: Any,
    unit: str,
    help: str,
    *,
    low: float | None = None,
    high: float | None = None,
    above: bool = False,
    below: bool = False,
    finite: bool = True,
    choices: tuple[str, ...] | None = None,
    kernel: str | None = None,
    encode: Any = None,
) -> Any:
    """A dataclass field with its documentation and its checks, declared once.

    Args:
        default, unit, help: the default, its unit, one line of help (``sracomp config``).
        low, high: the valid range of a number (or of each of a tuple's numbers): ``>= low``
            (``> low`` with ``above``) and ``<= high`` (``< high`` with ``below``);
            :func:`check_options` enforces it.
        finite: refuse inf and NaN (NaN is refused by any range).
        choices: the valid values of a string option.
        kernel: the field of the control step's parameter record that holds this option
            (:mod:`sracomp.compensation.state`); None when the kernels do not read it.
        encode: ``encode(value, config)`` → the kernel value, when it is not the value itself
            (a bool as 0/1 and a choice as its position in ``choices`` are the defaults).
    """
    metadata = {"unit": unit, "help": help, "low": low, "high": high, "above": above,
                "below": below, "finite": finite, "choices": choices, "kernel": kernel,
                "encode": encode}  # fmt: skip
    return dataclasses.field(default=default, metadata=metadata)


def _range_text(meta: Mapping[str, Any]) -> str:
    parts = []
    if meta.get("low") is not None:
        parts.append(f"{'>' if meta.get('above') else '>='} {meta['low']:g}")
    if meta.get("high") is not None:
        parts.append(f"{'<' if meta.get('below') else '<='} {meta['high']:g}")
    finite = "a finite number" if meta.get("finite", True) else "a number"
    return f"{finite} {' and '.join(parts)}".strip()


def check_value(cls: type, name: str, value: Any) -> None:
    """Check ``value`` against option ``name`` of dataclass ``cls`` (its ``choices``, or its
    range for a number or each number of a tuple); ConfigError naming the option."""
    meta = next(f.metadata for f in dataclasses.fields(cls) if f.name == name)
    choices = meta.get("choices")
    if choices is not None:
        if value not in choices:
            raise ConfigError(f"{name} must be one of {', '.join(choices)}, not {value!r}")
        return
    if isinstance(value, bool) or not isinstance(value, (int, float, tuple)):
        return
    low, high = meta.get("low"), meta.get("high")
    above, below = meta.get("above"), meta.get("below")
    for x in value if isinstance(value, tuple) else (value,):
        ok = isinstance(x, (int, float)) and not (meta.get("finite", True) and not math.isfinite(x))
        ok = ok and not math.isnan(x)
        ok = ok and (low is None or (x > low if above else x >= low))
        ok = ok and (high is None or (x < high if below else x <= high))
        if not ok:
            raise ConfigError(f"{name} must be {_range_text(meta)}, got {format_value(value)}")


def check_options(obj: Any) -> None:
    """:func:`check_value` on every field of dataclass instance ``obj`` (its
    ``__post_init__`` calls this: a bad option fails at construction, by name)."""
    for f in dataclasses.fields(obj):
        check_value(type(obj), f.name, getattr(obj, f.name))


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

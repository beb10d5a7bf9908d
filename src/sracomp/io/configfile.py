"""Reading sracomp configuration files (TOML).

A config file holds one table per configurable part, e.g.::

    [controller]
    method = "rjm"
    k_p = 5.0

Keys are the fields of the matching dataclass (``sracomp config`` lists them with units and
defaults); an unknown table or key is an error, never silently ignored.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sracomp.config import from_mapping
from sracomp.errors import ConfigError


def table_keys(path: str | Path, table: str) -> frozenset[str]:
    """The keys a (valid, already loaded) config file sets in ``[table]``; empty without it."""
    data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    value = data.get(table, {})
    return frozenset(value) if isinstance(value, dict) else frozenset()


def load_toml(path: str | Path, sections: Mapping[str, type]) -> dict[str, Any]:
    """Read a TOML file whose top-level tables are ``sections`` (name -> dataclass).

    Returns ``{section: instance}`` for the tables present. Unknown tables or keys, and files
    that are not valid TOML, raise :class:`ConfigError` naming the file.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {p}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read config {p}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config {p} is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - set(sections))
    if unknown:
        raise ConfigError(
            f"config {p}: unknown table {', '.join(unknown)}; known: {', '.join(sections)}"
        )
    out: dict[str, Any] = {}
    for name, value in data.items():
        if not isinstance(value, dict):
            raise ConfigError(f"config {p}: {name} must be a table ([{name}])")
        try:
            out[name] = from_mapping(sections[name], value, name)
        except ConfigError as exc:
            raise ConfigError(f"config {p}: {exc}") from None
    return out

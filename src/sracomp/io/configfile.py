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

#: Largest config file read (bytes): a sracomp config is a few kB; a bigger "config" is some
#: other file (or /dev/zero), refused before it is parsed.
MAX_CONFIG_BYTES = 1 << 20


def read_config_text(p: Path) -> str:
    """The text of config file ``p`` (UTF-8), at most :data:`MAX_CONFIG_BYTES`; raises
    :class:`ConfigError` naming the file when it is missing, unreadable, larger or not UTF-8."""
    try:
        with p.open("rb") as f:
            data = f.read(MAX_CONFIG_BYTES + 1)
        if len(data) > MAX_CONFIG_BYTES:
            raise ConfigError(
                f"config {p} is larger than {MAX_CONFIG_BYTES >> 20} MB: not a sracomp config "
                "(a few kB of TOML)"
            )
        return data.decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {p}") from None
    except IsADirectoryError:
        raise ConfigError(f"{p} is a folder, not a config file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read config {p}: {exc}") from None


def table_keys(path: str | Path, table: str) -> frozenset[str]:
    """The keys a (valid, already loaded) config file sets in ``[table]``; empty without it."""
    data = tomllib.loads(read_config_text(Path(path)))
    value = data.get(table, {})
    return frozenset(value) if isinstance(value, dict) else frozenset()


def load_toml(path: str | Path, sections: Mapping[str, type]) -> dict[str, Any]:
    """Read a TOML file whose top-level tables are ``sections`` (name -> dataclass).

    Returns ``{section: instance}`` for the tables present. Unknown tables or keys, and files
    that are not valid TOML, raise :class:`ConfigError` naming the file.
    """
    p = Path(path)
    text = read_config_text(p)
    try:
        data = tomllib.loads(text)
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

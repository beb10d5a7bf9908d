"""Writing files so that a reader never sees half of one: one file (:func:`atomic_write`,
:func:`write_text`, :func:`write_json`) or a folder of outputs all or nothing
(:func:`commit_files`)."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from contextlib import suppress
from pathlib import Path
from typing import Any

import numpy as np

from sracomp.errors import SracompError


def prepare_dir(out: str | Path) -> Path:
    """Check, before any work, that ``out`` can become the output folder: not a file, and its
    nearest existing ancestor writable (it is created only when the outputs are committed).
    One-line error otherwise."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise SracompError(f"output folder {path} is a file")
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        raise SracompError(f"cannot create output folder {path}: {probe} is not writable")
    return path


def commit_files(
    out: str | Path, files: dict[str, Callable[[Path], None]], family: Sequence[str]
) -> list[Path]:
    """Write ``files`` (name → writer of that file's path) into ``out`` all or nothing.

    ``family``: every file name this kind of command writes; those of an older run that this
    one does not write are removed from ``out``. Returns the written paths.
    """
    path = prepare_dir(out)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    except OSError as exc:
        raise SracompError(f"cannot create output folder {path}: {exc.strerror or exc}") from None
    try:
        for name, write in files.items():
            write(tmp / name)
        umask = os.umask(0)
        os.umask(umask)
        for name in files:
            os.chmod(tmp / name, 0o666 & ~umask)  # ordinary files, whatever the writer made
        os.chmod(tmp, 0o777 & ~umask)
        if not path.exists():
            os.rename(tmp, path)
        else:
            for name in family:
                if name not in files:
                    (path / name).unlink(missing_ok=True)
            for name in files:
                os.replace(tmp / name, path / name)
            tmp.rmdir()
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [path / name for name in files]


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then move it to ``path``."""
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        with suppress(OSError):
            tmp.unlink()
        raise


def write_text(path: Path, text: str) -> None:
    """Atomically write ``text`` (UTF-8) to ``path``."""
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json(path: Path, data: Any) -> None:
    """Atomically write ``data`` as indented JSON (NaN written as null)."""
    write_text(path, json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n")


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if np.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj

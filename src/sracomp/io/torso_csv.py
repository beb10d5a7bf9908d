"""Torso trajectories from CSV files.

Format: comma-separated, one header row naming the columns, then one row per sample:

* ``t`` — time (s), strictly increasing;
* ``px, py, pz`` — torso position in Σ_I (m, Z up);
* ``qw, qx, qy, qz`` — torso orientation, quaternion (w, x, y, z);
* optionally ``vx, vy, vz`` — torso velocity in Σ_I (m/s); if any of these cells is empty the
  velocity columns are ignored (``sracomp record`` leaves them empty when the stream carries no
  velocity).

The ``torso_p*``/``torso_q*`` columns of sracomp's own ``trajectory.csv`` are accepted too, so a
run's output can be fed back in. So is a table of segment positions as MVN exports them
(``ms`` — milliseconds, any origin — or ``t`` in s, then ``<Segment>_x, _y, _z`` in m, Σ_I,
Z up, e.g. the public emokine dancer data): the ``segment`` columns (T8 by default) are the
torso position, and its orientation, which such a table lacks, is held at the identity (the
run then compensates translation only, and the report says so). Extra columns are ignored.
A UTF-8 byte-order mark (spreadsheet exports) is skipped. A last row cut off mid-write (no line
end: a recording killed while writing)
is left out; every other row must be complete.

Implausible content is refused with its line number rather than run: positions beyond
:data:`~sracomp.motion.trajectory.MAX_POSITION` m, quaternions whose norm is off by more than
:data:`~sracomp.motion.trajectory.QUAT_NORM_TOLERANCE`, and time steps that look like
milliseconds (see :func:`~sracomp.motion.trajectory.check_samples`).
"""

from __future__ import annotations

import csv
import math
from array import array
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from sracomp.errors import TrajectoryError
from sracomp.motion.trajectory import BODY_SEGMENTS, TorsoTrajectory, check_samples

_ALIASES = {
    "px": "torso_px",
    "py": "torso_py",
    "pz": "torso_pz",
    "qw": "torso_qw",
    "qx": "torso_qx",
    "qy": "torso_qy",
    "qz": "torso_qz",
}
_REQUIRED = ("t", "px", "py", "pz", "qw", "qx", "qy", "qz")


def _segment_positions(header: list[str], segment: str) -> tuple[dict[str, int], bool] | None:
    """Column indices of a segment-positions table's time and ``segment`` position, and
    whether its time is in milliseconds; None if the header is not such a table."""
    cols = [f"{segment}_{a}" for a in "xyz"]
    if not all(c in header for c in cols):
        return None
    time_col = "ms" if "ms" in header else ("t" if "t" in header else None)
    if time_col is None:
        return None
    index = {"t": header.index(time_col)}
    index.update({k: header.index(c) for k, c in zip(("px", "py", "pz"), cols, strict=True)})
    return index, time_col == "ms"


def read_torso_csv(path: str | Path, segment: str = "T8") -> TorsoTrajectory:
    """Read a torso trajectory CSV (see the module docstring; ``segment``: the column prefix
    of a segment-positions table). The rows are streamed: only the columns used are kept, as
    float arrays (a 100 MB, 71-column table costs its torso columns, not its text).

    Raises:
        TrajectoryError: naming the file, the row and the problem (missing column, a value
            that is not a number, NaN, time not increasing, ...).
    """
    p = Path(path)
    if p.is_dir():
        raise TrajectoryError(f"{p} is a folder, not a trajectory CSV file")
    try:
        unterminated = _ends_unterminated(p)
        with p.open(newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            header = [h.strip() for h in next(reader, [])]
            positions = None if "px" in header or "torso_px" in header else _segment_positions(
                header, segment
            )
            if positions is not None:
                index, in_ms = positions
                body = _body_columns(header)  # the wearer's other segments, where present
                index.update(body)
                cols = ("t", "px", "py", "pz", *body)
                data, _ = _numbers(p, reader, index, cols, (), unterminated)
                return _positions_trajectory(p, data, in_ms, segment, list(body))
            index = _columns(p, header)
            velocity = ("vx", "vy", "vz") if all(k in index for k in ("vx", "vy", "vz")) else ()
            data, has_v = _numbers(p, reader, index, _REQUIRED, velocity, unterminated)
    except FileNotFoundError:
        raise TrajectoryError(f"trajectory file not found: {p}") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryError(f"cannot read trajectory {p}: {exc}") from None
    problem = check_samples(data[:, 0], data[:, 1:4], data[:, 4:8])
    if problem is not None:
        row, why = problem
        raise TrajectoryError(f"{p}: line {row + 2}: {why}")
    v = data[:, 8:11] if has_v else None
    return TorsoTrajectory(
        data[:, 0], data[:, 1:4], data[:, 4:8], v, name=p.stem, source=str(p), recorded=True
    )


def _ends_unterminated(p: Path) -> bool:
    """True when the file's last byte is not a line end (a row cut off while being written)."""
    with p.open("rb") as fb:
        fb.seek(0, 2)
        if fb.tell() == 0:
            return False
        fb.seek(-1, 2)
        return fb.read(1) not in (b"\n", b"\r")


def _columns(p: Path, header: list[str]) -> dict[str, int]:
    """The column index of each required (and velocity) column of a torso table."""
    index: dict[str, int] = {}
    for name in (*_REQUIRED, "vx", "vy", "vz"):
        for candidate in (name, _ALIASES.get(name, "")):
            if candidate in header:
                index[name] = header.index(candidate)
                break
    missing = [name for name in _REQUIRED if name not in index]
    if missing:
        raise TrajectoryError(
            f"{p}: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
            f"(header: {', '.join(header) or 'empty'})"
        )
    return index


def _body_columns(header: list[str]) -> dict[str, int]:
    """The columns of the wearer's segments (:data:`~sracomp.motion.trajectory.BODY_SEGMENTS`)
    a segment-positions table has, all three axes of each: ``{"Head_x": index, …}``."""
    found: dict[str, int] = {}
    for name in BODY_SEGMENTS:
        cols = [f"{name}_{a}" for a in "xyz"]
        if all(c in header for c in cols):
            found.update({c: header.index(c) for c in cols})
    return found


def _positions_trajectory(
    p: Path, data: np.ndarray, in_ms: bool, segment: str, body: list[str] | None = None
) -> TorsoTrajectory:
    """A segment-positions table's ``segment`` as a torso trajectory (orientation: identity),
    carrying the wearer's segments of the columns ``body`` (after the first four of ``data``)."""
    t = data[:, 0] - data[0, 0]
    if in_ms:
        t = t / 1000.0
    q = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1))
    problem = check_samples(t, data[:, 1:4], q)
    if problem is not None:
        row, why = problem
        raise TrajectoryError(f"{p}: line {row + 2}: {why}")
    traj = TorsoTrajectory(
        t, data[:, 1:4], q, name=p.stem,
        source=f"{p} (segment {segment} positions; no orientation: held at the identity)",
        recorded=True,
    )  # fmt: skip
    if body:
        segments = np.full((len(t), len(BODY_SEGMENTS), 3), np.nan)
        for c, name in enumerate(body, 4):
            seg, axis = name.rsplit("_", 1)
            segments[:, BODY_SEGMENTS.index(seg), "xyz".index(axis)] = data[:, c]
        traj.with_body(segments)
    return traj


def _value(p: Path, row: list[str], column: int, name: str, line: int) -> float:
    try:
        value = float(row[column])
    except (IndexError, ValueError):
        raise TrajectoryError(f"{p}: line {line}: column {name} is not a number") from None
    if not math.isfinite(value):
        raise TrajectoryError(f"{p}: line {line}: column {name} is not finite ({value})")
    return value


def _numbers(
    p: Path,
    rows: Iterable[list[str]],
    index: dict[str, int],
    cols: Sequence[str],
    optional: Sequence[str],
    drop_last: bool,
) -> tuple[np.ndarray, bool]:
    """The columns ``cols`` of ``rows`` as finite floats (one-line errors naming the line),
    and ``optional``'s after them when every row has them (the bool says so). ``drop_last``:
    the last row was cut off mid-write and is left out."""
    out = [array("d") for _ in (*cols, *optional)]
    has_opt = bool(optional)
    pending: tuple[int, list[str]] | None = None  # parsed once the next row comes

    def take(line: int, row: list[str]) -> None:
        nonlocal has_opt
        for c, name in enumerate(cols):
            out[c].append(_value(p, row, index[name], name, line))
        if has_opt:
            if not all(len(row) > index[k] and row[index[k]].strip() for k in optional):
                has_opt = False  # a row without them: the optional columns are ignored
                return
            for c, name in enumerate(optional, len(cols)):
                out[c].append(_value(p, row, index[name], name, line))

    for line, row in enumerate(rows, 2):  # 1-based, after the header
        if pending is not None:
            take(*pending)
        pending = (line, row)
    if pending is not None and not drop_last:
        take(*pending)
    if len(out[0]) < 2:
        raise TrajectoryError(f"{p}: need at least 2 samples, found {len(out[0])}")
    used = out if has_opt else out[: len(cols)]
    return np.column_stack([np.frombuffer(a, dtype=np.float64) for a in used]), has_opt

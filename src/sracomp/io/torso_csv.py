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
from pathlib import Path

import numpy as np

from sracomp.errors import TrajectoryError
from sracomp.motion.trajectory import TorsoTrajectory, check_samples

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
    of a segment-positions table).

    Raises:
        TrajectoryError: naming the file, the row and the problem (missing column, a value
            that is not a number, NaN, time not increasing, ...).
    """
    p = Path(path)
    try:
        with p.open(newline="", encoding="utf-8-sig") as fh:
            text = fh.read()
        reader = csv.reader(text.splitlines(keepends=True))
        header = [h.strip() for h in next(reader, [])]
        rows = list(reader)
        if rows and text and not text.endswith(("\n", "\r")):
            rows.pop()  # cut off while being written
    except FileNotFoundError:
        raise TrajectoryError(f"trajectory file not found: {p}") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryError(f"cannot read trajectory {p}: {exc}") from None
    positions = None if "px" in header or "torso_px" in header else _segment_positions(
        header, segment
    )
    if positions is not None:
        return _read_positions_table(p, rows, *positions, segment)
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
    has_v = all(k in index for k in ("vx", "vy", "vz")) and all(
        len(row) > index[k] and row[index[k]].strip() for row in rows for k in ("vx", "vy", "vz")
    )
    cols = list(_REQUIRED) + (["vx", "vy", "vz"] if has_v else [])
    data = _numbers(p, rows, index, cols)
    problem = check_samples(data[:, 0], data[:, 1:4], data[:, 4:8])
    if problem is not None:
        row, why = problem
        raise TrajectoryError(f"{p}: line {row + 2}: {why}")
    v = data[:, 8:11] if has_v else None
    return TorsoTrajectory(
        data[:, 0], data[:, 1:4], data[:, 4:8], v, name=p.stem, source=str(p), recorded=True
    )


def _read_positions_table(
    p: Path, rows: list[list[str]], index: dict[str, int], in_ms: bool, segment: str
) -> TorsoTrajectory:
    """A segment-positions table's ``segment`` as a torso trajectory (orientation: identity)."""
    data = _numbers(p, rows, index, ["t", "px", "py", "pz"])
    t = data[:, 0] - data[0, 0]
    if in_ms:
        t = t / 1000.0
    q = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1))
    problem = check_samples(t, data[:, 1:4], q)
    if problem is not None:
        row, why = problem
        raise TrajectoryError(f"{p}: line {row + 2}: {why}")
    return TorsoTrajectory(
        t, data[:, 1:4], q, name=p.stem,
        source=f"{p} (segment {segment} positions; no orientation: held at the identity)",
        recorded=True,
    )  # fmt: skip


def _numbers(p: Path, rows: list[list[str]], index: dict[str, int], cols: list[str]) -> np.ndarray:
    """The columns ``cols`` of ``rows`` as finite floats (one-line errors naming the line)."""
    data = np.empty((len(rows), len(cols)))
    for r, row in enumerate(rows):
        line = r + 2  # 1-based, after the header
        for c, name in enumerate(cols):
            try:
                value = float(row[index[name]])
            except (IndexError, ValueError):
                raise TrajectoryError(f"{p}: line {line}: column {name} is not a number") from None
            if not math.isfinite(value):
                raise TrajectoryError(f"{p}: line {line}: column {name} is not finite ({value})")
            data[r, c] = value
    if len(rows) < 2:
        raise TrajectoryError(f"{p}: need at least 2 samples, found {len(rows)}")
    return data

"""Mount-calibration sessions as CSV: torso samples, joint positions and optional tracker points.

Format: one header row, then one row per sample:

* ``t`` — time (s), strictly increasing;
* ``px, py, pz`` — torso position in Σ_I (m); ``qw, qx, qy, qz`` — its orientation
  (quaternion w, x, y, z), as the suit gave them;
* ``q_<joint>`` — each controlled joint's measured position (rad or m), named as in the URDF;
* optionally ``ee_x, ee_y, ee_z`` — the EE position an external tracker measured, in the
  tracker's frame (m). With them ``sracomp calibrate`` runs the tracker procedure, without them
  the fixed-point one (the EE held on one point of the world while the wearer moved).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sracomp.errors import TrajectoryError
from sracomp.io.partial_csv import PartialCsv
from sracomp.motion.trajectory import check_samples
from sracomp.spatial import FloatArray

TORSO = ("t", "px", "py", "pz", "qw", "qx", "qy", "qz")
TRACKER = ("ee_x", "ee_y", "ee_z")


@dataclass(frozen=True)
class SessionData:
    """A session read back: times (s), torso positions (m), quaternions (w, x, y, z), joints
    (rad), tracker points (m) or None."""

    t: FloatArray
    p_h: FloatArray
    q_h: FloatArray
    q: FloatArray
    tracked: FloatArray | None


def write_session_csv(
    path: str | Path,
    t: FloatArray,
    p_h: FloatArray,
    q_h: FloatArray,
    q: FloatArray,
    joint_names: Sequence[str],
    tracked: FloatArray | None = None,
) -> None:
    """Write a session (see the module docstring)."""
    cols = [*TORSO, *(f"q_{j}" for j in joint_names), *(TRACKER if tracked is not None else ())]
    parts = [np.asarray(t)[:, None], p_h, q_h, q] + ([tracked] if tracked is not None else [])
    data = np.hstack(parts)
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")


def _rows(p: Path, what: str) -> list[list[str]]:
    """The CSV rows of ``p`` (a byte-order mark skipped); one-line errors naming ``what``."""
    try:
        with p.open(newline="", encoding="utf-8-sig") as fh:
            return list(csv.reader(fh))
    except FileNotFoundError:
        raise TrajectoryError(f"{what} file not found: {p}") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryError(f"cannot read {what} {p}: {exc}") from None


def _numbers(p: Path, rows: list[list[str]], idx: list[int]) -> FloatArray:
    """The columns ``idx`` of the data rows (after the header) as floats."""
    data = np.empty((len(rows) - 1, len(idx)))
    for r, row in enumerate(rows[1:]):
        try:
            data[r] = [float(row[i]) for i in idx]
        except (IndexError, ValueError):
            raise TrajectoryError(f"{p}: line {r + 2}: a cell is missing or not a number") from None
    return data


def read_session_csv(path: str | Path, joint_names: Sequence[str]) -> SessionData:
    """Read a session for an arm with ``joint_names``.

    Raises:
        TrajectoryError: naming the file, the line and the problem.
    """
    p = Path(path)
    rows = _rows(p, "session")
    if not rows:
        raise TrajectoryError(f"{p}: empty file")
    header = [h.strip() for h in rows[0]]
    joints = [f"q_{j}" for j in joint_names]
    missing = [c for c in (*TORSO, *joints) if c not in header]
    if missing:
        raise TrajectoryError(
            f"{p}: missing column(s) {', '.join(missing)} (header: {', '.join(header)})"
        )
    has_tracker = all(c in header for c in TRACKER)
    cols = [*TORSO, *joints, *(TRACKER if has_tracker else ())]
    data = _numbers(p, rows, [header.index(c) for c in cols])
    if not np.all(np.isfinite(data)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(data), axis=1))[0])
        raise TrajectoryError(f"{p}: line {bad + 2}: a value is not finite")
    if len(data) < 2 or np.any(np.diff(data[:, 0]) <= 0.0):
        raise TrajectoryError(f"{p}: t must increase strictly, over at least 2 samples")
    problem = check_samples(data[:, 0], data[:, 1:4], data[:, 4:8])
    if problem is not None:
        raise TrajectoryError(f"{p}: line {problem[0] + 2}: {problem[1]}")
    n = len(joints)
    return SessionData(
        t=data[:, 0],
        p_h=data[:, 1:4],
        q_h=data[:, 4:8] / np.linalg.norm(data[:, 4:8], axis=1, keepdims=True),
        q=data[:, 8 : 8 + n],
        tracked=data[:, 8 + n : 11 + n] if has_tracker else None,
    )


class SessionWriter(PartialCsv):
    """Writes a session while it is recorded (the live loop's ``on_sample``, ``record
    --joints``): a :class:`~sracomp.io.partial_csv.PartialCsv` of the columns above — rows in
    ``NAME.partial.csv`` beside ``path``, flushed every 0.5 s, renamed by :meth:`close`."""

    def __init__(
        self,
        path: str | Path,
        joint_names: Sequence[str],
        tracker: bool = False,
        *,
        option: str = "--session",
        force: bool = False,
    ) -> None:
        self.tracker = tracker
        cols = [*TORSO, *(f"q_{j}" for j in joint_names), *(TRACKER if tracker else ())]
        super().__init__(path, cols, option, force)

    def write(
        self,
        t: float,
        p_h: FloatArray,
        q_h: FloatArray,
        q: FloatArray,
        tracked: FloatArray | None = None,
    ) -> None:
        """One sample: time (s), torso position (m), quaternion (w, x, y, z), joints (rad), and
        with ``tracker`` the tracker's EE position (m; a sample without one is left out)."""
        if self.tracker and tracked is None:
            return
        cells = [t, *p_h, *q_h, *q, *(tracked if self.tracker else ())]
        self.row([f"{float(x):.9g}" for x in cells])

    def close(self) -> Path:
        """Finish the file (:meth:`~sracomp.io.partial_csv.PartialCsv.finish`); its path."""
        return self.finish()


def read_tracker_csv(path: str | Path) -> tuple[FloatArray, FloatArray]:
    """An optical tracker's EE log: columns ``t`` (s, on the session's clock) and ``x, y, z``
    (or ``ee_x, ee_y, ee_z``; m, the tracker's frame). Returns (times, points).

    Raises:
        TrajectoryError: naming the file, the line and the problem.
    """
    p = Path(path)
    rows = _rows(p, "tracker log")
    header = [h.strip() for h in rows[0]] if rows else []
    names = next((c for c in (("t", "x", "y", "z"), ("t", *TRACKER)) if set(c) <= set(header)),
                 None)  # fmt: skip
    if names is None:
        raise TrajectoryError(f"{p}: needs columns t, x, y, z (header: {', '.join(header)})")
    data = _numbers(p, rows, [header.index(c) for c in names])
    if len(data) < 2 or not np.all(np.isfinite(data)) or np.any(np.diff(data[:, 0]) <= 0.0):
        raise TrajectoryError(f"{p}: needs ≥ 2 finite rows with t strictly increasing")
    return data[:, 0], data[:, 1:]


def merge_tracker(session: SessionData, t: FloatArray, points: FloatArray) -> SessionData:
    """The session with the tracker's points linearly interpolated at its sample times; the
    samples outside the tracker log's time span are left out."""
    keep = (session.t >= t[0]) & (session.t <= t[-1])
    if np.count_nonzero(keep) < 2:
        raise TrajectoryError("the tracker log does not overlap the session in time")
    ts = session.t[keep]
    tracked = np.column_stack([np.interp(ts, t, points[:, i]) for i in range(3)])
    return SessionData(ts, session.p_h[keep], session.q_h[keep], session.q[keep], tracked)

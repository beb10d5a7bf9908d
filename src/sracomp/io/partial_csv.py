"""CSV files written while recording, that a kill or a full disk cannot take away.

Rows go to ``NAME.partial.csv`` beside the final ``NAME.csv``, flushed to disk (and fsynced)
every :data:`FLUSH_EVERY` s, so a reader can parse the file up to its last complete row even
after SIGKILL. :meth:`PartialCsv.finish` renames it to the final name — unless a write failed:
then the partial file stays where it is, with every row flushed before the failure (and the
error says how many: :attr:`PartialCsv.on_disk`); with none flushed it is removed, and a
partial file without a data row never blocks the same ``--out``.
``sracomp record`` (torso samples or calibration sessions), ``run --session`` and the ROS node's
session recorder all write through it.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Sequence
from pathlib import Path

from sracomp.errors import SracompError

#: How often the rows are flushed to disk (s).
FLUSH_EVERY = 0.5


def check_csv_out(path: str | Path, option: str = "--out", force: bool = False) -> Path:
    """Check, before any work, that ``path`` can be written as a CSV (one-line errors naming
    ``option``); returns the partial file's path beside it. A recording is never overwritten:
    an existing ``path``, or a partial file left by a recording that was killed (its rows are
    the rescue), is refused unless ``force``."""
    out = Path(path)
    if out.suffix.lower() != ".csv":
        raise SracompError(f"{option} writes CSV: give FILE.csv")
    if out.is_dir():
        raise SracompError(f"{option} {out} is a folder: give a file name, FILE.csv")
    partial = out.with_name(f"{out.stem}.partial.csv")
    if not force and partial.exists() and _has_rows(partial):
        raise SracompError(
            f"{option}: {partial} holds the rows of an earlier recording that did not finish; "
            "rename or move it (or give --force to replace it)"
        )
    if not force and out.exists():
        raise SracompError(
            f"{option}: {out} exists and a recording is never overwritten; choose a new name "
            "(or give --force to replace it)"
        )
    if not out.parent.is_dir():
        raise SracompError(f"{option}: folder {out.parent} does not exist")
    if not os.access(out.parent, os.W_OK):
        raise SracompError(f"{option}: cannot write in folder {out.parent} (permission denied)")
    return partial


def _has_rows(path: Path) -> bool:
    """True when the CSV at ``path`` holds a data row after its header (a partial file with
    none — a disk full before the first flush, a kill before the first row — rescues nothing
    and does not block the same ``--out``)."""
    try:
        with path.open("rb") as fh:
            fh.readline()
            return bool(fh.readline().strip())
    except OSError:
        return True  # unreadable: keep it, and say so at the check


class PartialCsv:
    """A CSV of ``columns`` being recorded to ``path`` (see the module docstring)."""

    def __init__(
        self, path: str | Path, columns: Sequence[str], option: str = "--out", force: bool = False
    ) -> None:
        self.path = Path(path)
        self.partial = check_csv_out(self.path, option, force)
        self.rows = 0
        #: Rows known to be on disk (at the last successful flush, or all of them once done).
        self.on_disk = 0
        self.failed = False
        try:
            self._fh = self.partial.open("w", encoding="utf-8")
            self._fh.write(",".join(columns) + "\n")
        except OSError as exc:
            raise SracompError(f"cannot write {self.partial}: {exc.strerror}") from None
        self._flushed = time.monotonic()

    def row(self, cells: Sequence[str]) -> None:
        """Append one row of already formatted cells."""
        try:
            self._fh.write(",".join(cells) + "\n")
        except OSError as exc:
            self.failed = True
            raise self._kept(exc) from None
        self.rows += 1
        self.tick()

    def tick(self) -> None:
        """Flush (and fsync) if :data:`FLUSH_EVERY` has passed since the last flush: called by
        :meth:`row` and by a recording loop each cycle, so rows never wait longer on disk
        when the stream pauses or ends."""
        now = time.monotonic()
        if now - self._flushed < FLUSH_EVERY:
            return
        try:  # a reader, or a kill, sees these rows
            self._fh.flush()
            os.fsync(self._fh.fileno())
        except OSError as exc:
            self.failed = True
            raise self._kept(exc) from None
        self._flushed = now
        self.on_disk = self.rows

    def _kept(self, exc: OSError) -> SracompError:
        """The error of a failed write, saying truly what is kept: the rows flushed before it
        — or, when none reached the disk, nothing (the empty partial file is removed)."""
        if self.on_disk == 0:
            self._discard()
            return SracompError(
                f"cannot write {self.partial}: {exc.strerror}; no row had reached the disk, "
                "nothing is kept (the empty file is removed)"
            )
        return SracompError(
            f"cannot write {self.partial}: {exc.strerror}; the {self.on_disk} rows flushed "
            "before it are kept there"
        )

    def _discard(self) -> None:
        with contextlib.suppress(OSError):  # the disk is full: the buffered rows are lost
            self._fh.close()
        self.partial.unlink(missing_ok=True)

    def finish(self) -> Path:
        """Close the file; rename it to :attr:`path` and return that — or, after a write error,
        keep and return the partial file (a failure to close is such an error, raised); with
        no rows, remove it and return :attr:`path` (which then does not exist)."""
        if self._fh.closed:  # discarded after a failure with nothing on disk
            return self.path
        try:
            self._fh.close()
        except OSError as exc:
            self.failed = True
            raise self._kept(exc) from None
        if self.failed:
            return self.partial
        if self.rows == 0:
            self.partial.unlink(missing_ok=True)
            return self.path
        try:
            self.partial.replace(self.path)
            self.on_disk = self.rows
        except OSError as exc:
            raise SracompError(
                f"cannot move {self.partial} to {self.path}: {exc.strerror}; the {self.rows} "
                f"rows are in {self.partial}"
            ) from None
        return self.path

"""PartialCsv on a disk that fills: what the error says is what is on disk (issue 35)."""

from __future__ import annotations

import errno
import io

import pytest

from sracomp.errors import SracompError
from sracomp.io.partial_csv import PartialCsv, check_csv_out


class FullAfter(io.StringIO):
    """A file whose writes fail with ENOSPC once ``limit`` characters were written."""

    def __init__(self, real, limit: int) -> None:
        super().__init__()
        self.real, self.left = real, limit

    def write(self, text: str) -> int:
        if len(text) > self.left:
            raise OSError(errno.ENOSPC, "No space left on device")
        self.left -= len(text)
        return self.real.write(text)

    def flush(self) -> None:
        self.real.flush()

    def fileno(self) -> int:
        return self.real.fileno()

    def close(self) -> None:
        self.real.close()
        super().close()


def test_a_disk_full_before_any_flush_keeps_nothing_and_says_so(tmp_path):
    out = tmp_path / "rec.csv"
    w = PartialCsv(out, ["t", "x"])
    w._fh = FullAfter(w._fh, 0)
    with pytest.raises(SracompError, match="nothing is kept") as err:
        w.row(["0", "1"])
    assert "kept there" not in str(err.value)
    assert not w.partial.exists() and w.on_disk == 0
    assert w.finish() == out and not out.exists()
    check_csv_out(out)  # the same --out is free again


def test_a_disk_full_after_a_flush_keeps_the_flushed_rows_and_counts_them(tmp_path):
    out = tmp_path / "rec.csv"
    w = PartialCsv(out, ["t", "x"])
    for k in range(5):
        w.row([str(k), "1"])
    w._flushed = -1e9
    w.tick()  # 5 rows on disk
    w._fh = FullAfter(w._fh, 8)
    with pytest.raises(SracompError, match="the 5 rows flushed before it are kept"):
        for k in range(5, 50):
            w.row([str(k), "1"])
    assert w.on_disk == 5 and w.partial.exists()
    lines = w.partial.read_text().splitlines()
    assert lines[0] == "t,x" and len(lines) - 1 >= 5


def test_a_partial_file_without_rows_does_not_block_the_same_out(tmp_path):
    out = tmp_path / "rec.csv"
    partial = tmp_path / "rec.partial.csv"
    partial.write_text("t,x\n")
    check_csv_out(out)
    partial.write_text("t,x\n0,1\n")
    with pytest.raises(SracompError, match="did not finish"):
        check_csv_out(out)

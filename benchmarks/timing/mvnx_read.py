"""MVNX reading speed (MB/s) and peak memory on generated files of two lengths.

Usage: python -m benchmarks.timing.mvnx_read [--minutes 1,5] [--keep DIR] [--json]

Writes full-body MVNX v4 files (23 segments, 60 Hz, orientation/position/velocity/
acceleration/angularVelocity per frame) of each length, then reads the torso trajectory of
each with sracomp's streaming reader. Speed is timed without tracing; then the peak Python heap
(tracemalloc) of the bare parser, which should not grow with the file, and of read_torso, which
grows only by the torso arrays it returns.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from sracomp.io.mvnx import MvnxReader, frames_from_trajectory, read_torso, write_mvnx
from sracomp.motion.trajectory import TorsoTrajectory


def long_motion(minutes: float) -> TorsoTrajectory:
    t = np.arange(0.0, 60.0 * minutes, 0.01)
    p = np.column_stack((0.05 * np.sin(0.7 * t), 0.05 * np.sin(0.3 * t), 1.3 + 0.02 * np.sin(t)))
    return TorsoTrajectory(t, p, np.tile([1.0, 0, 0, 0], (t.size, 1)), name="long")


def measure(path: Path, frames: int) -> dict[str, float]:
    size_mb = path.stat().st_size / 1e6
    start = time.perf_counter()
    torso = read_torso(path)
    elapsed = time.perf_counter() - start  # without tracemalloc, which slows parsing several-fold
    tracemalloc.start()
    parsed = sum(1 for _ in MvnxReader(path).frames())
    _, parser_peak = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    torso = read_torso(path)
    _, read_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert parsed == frames == len(torso.trajectory.t)
    traj = torso.trajectory
    returned = sum(a.nbytes for a in (traj.t, traj.p, traj.q, traj.v, traj.w))
    return {
        "frames": frames,
        "size_mb": size_mb,
        "seconds": elapsed,
        "mb_per_s": size_mb / elapsed,
        "frames_per_s": frames / elapsed,
        "parser_peak_mb": parser_peak / 1e6,
        "read_torso_peak_mb": read_peak / 1e6,
        "returned_arrays_mb": returned / 1e6,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", default="1,5")
    parser.add_argument("--keep", help="write the files here instead of a temporary folder")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    folder = Path(args.keep or tempfile.mkdtemp(prefix="mvnx_bench_"))
    rows = []
    for minutes in (float(m) for m in args.minutes.split(",")):
        path = folder / f"body_{minutes:g}min.mvnx"
        with path.open("w", encoding="utf-8") as fh:
            n = write_mvnx(
                fh, frames_from_trajectory(long_motion(minutes), rate=60.0), frame_rate=60.0
            )
        rows.append({"minutes": minutes, **measure(path, n)})
        if not args.keep:
            path.unlink()
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(
        f"{'minutes':>7s} {'frames':>7s} {'file MB':>8s} {'s':>6s} {'MB/s':>6s} {'frames/s':>9s} "
        f"{'parser peak MB':>14s} {'read_torso peak MB':>18s} {'result MB':>9s}"
    )
    for r in rows:
        print(
            f"{r['minutes']:7g} {r['frames']:7d} {r['size_mb']:8.1f} {r['seconds']:6.2f} "
            f"{r['mb_per_s']:6.1f} {r['frames_per_s']:9.0f} {r['parser_peak_mb']:14.2f} "
            f"{r['read_torso_peak_mb']:18.2f} {r['returned_arrays_mb']:9.2f}"
        )
    if len(rows) > 1:
        a, b = rows[0], rows[-1]
        print(
            f"file {b['size_mb'] / a['size_mb']:.1f}× larger → parser peak heap "
            f"{b['parser_peak_mb'] / a['parser_peak_mb']:.2f}×; read_torso grows by the torso "
            "arrays it returns"
        )


if __name__ == "__main__":
    main()

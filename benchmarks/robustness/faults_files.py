"""The ``files`` class of ``benchmarks/robustness/faults.py`` (issue 35): big and broken
recordings given to ``sracomp replay`` / ``evaluate``. Each is answered — run, or refused in
one line (exit 2, no traceback) — and timed, with the child's peak RSS (``os.wait4``) against
the same command's on a small file (the process's own baseline: Python, numba, Pinocchio).

Handled: answered within 30 s; a file of 100 MB or more costs at most twice its size in RSS
above the baseline; a refusal is one line of at most 600 characters; what a file holds is
what is replayed (the C3D whose header claims 65 535 frames replays the frames it holds).
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from sracomp.io.c3d_markers import write_c3d_markers

ROOT = Path(__file__).resolve().parents[2]
REAL = ROOT.parent / "shared" / "fixtures" / "real"
BIG = 100_000_000  # bytes
TIME_LIMIT = 30.0  # s


def _grow(src: Path, out: Path, size: int, header_lines: int, renumber=None) -> None:
    """``out``: ``src``'s first ``header_lines`` lines, then its other lines repeated (each
    passed through ``renumber(k, line)``) until the file has ``size`` bytes."""
    lines = src.read_text().splitlines()
    head, body = lines[:header_lines], lines[header_lines:]
    with out.open("w") as fh:
        fh.write("\n".join(head) + "\n")
        k = 0
        while fh.tell() < size:
            for line in body:
                fh.write((renumber(k, line) if renumber else line) + "\n")
                k += 1


def big_csv(tmp: Path) -> Path:
    """The dancer's segment positions (60 Hz) repeated to 100 MB, frames and ms renumbered."""
    src = REAL / "dancer_xsens_positions.csv"
    ms = np.diff(np.loadtxt(src, delimiter=",", skiprows=1, usecols=1, max_rows=2))[0]
    out = tmp / "big.csv"
    _grow(src, out, BIG, 1, lambda k, line: f"{k},{k * ms:.3f}," + line.split(",", 2)[2])
    return out


def big_bvh(tmp: Path) -> Path:
    """The walk's motion repeated to 100 MB, its ``Frames:`` line saying how many."""
    src = REAL / "walk.bvh"
    text = src.read_text()
    head, motion = text.split("MOTION", 1)
    rows = motion.strip().splitlines()
    frames = [r for r in rows[2:] if r.strip()]
    reps = BIG // (sum(len(r) + 1 for r in frames)) + 1
    out = tmp / "big.bvh"
    with out.open("w") as fh:
        fh.write(f"{head}MOTION\nFrames: {reps * len(frames)}\n{rows[1]}\n")
        block = "\n".join(frames) + "\n"
        for _ in range(reps):
            fh.write(block)
    return out


def big_mvnx(tmp: Path) -> Path:
    """A full-body MVNX v4 (23 segments, 60 Hz, every kinematic field) of about 100 MB."""
    from benchmarks.timing.mvnx_read import long_motion
    from sracomp.io.mvnx import frames_from_trajectory, write_mvnx

    out = tmp / "big.mvnx"

    def write(minutes: float) -> int:
        with out.open("w", encoding="utf-8") as fh:
            write_mvnx(fh, frames_from_trajectory(long_motion(minutes), rate=60.0),
                       frame_rate=60.0)  # fmt: skip
        return out.stat().st_size

    per_minute = write(0.2) / 0.2  # a short one for the size per minute, then the real one
    write(BIG / per_minute)
    return out


def big_bag(tmp: Path, csv: Path) -> Path:
    """A ROS 1 bag of about 100 MB (the bridge's TF, joint states and EE pose of a replay of
    the first 46 000 rows of ``csv``: ``replay --write-bag``)."""
    part = tmp / "part.csv"
    with csv.open() as src, part.open("w") as dst:
        for _, line in zip(range(46_001), src, strict=False):
            dst.write(line)
    out = tmp / "big.bag"
    subprocess.run([sys.executable, "-m", "sracomp", "replay", str(part), "--write-bag",
                    str(out), "--out", str(tmp / "bag_run"), "--no-figure"], check=True,
                   capture_output=True)  # fmt: skip
    return out


def hostile(tmp: Path) -> dict[str, tuple[list[str], Path | None]]:
    """name → (sracomp argv, the file whose size is judged or None)."""
    cases: dict[str, tuple[list[str], Path | None]] = {}
    csv, bvh, mvnx = big_csv(tmp), big_bvh(tmp), big_mvnx(tmp)
    bag = big_bag(tmp, csv)
    cases["CSV 100 MB (10 min at 250 Hz)"] = (["replay", str(csv)], csv)
    cases["BVH 100 MB (24 min at 120 Hz)"] = (["replay", str(bvh)], bvh)
    cases[f"MVNX {mvnx.stat().st_size / 1e6:.0f} MB (full body v4)"] = (["replay", str(mvnx)],
                                                                       mvnx)  # fmt: skip
    cases[f"ROS 1 bag {bag.stat().st_size / 1e6:.0f} MB (TF)"] = (["replay", str(bag)], bag)
    line = tmp / "line.mvnx"
    with line.open("w") as fh:
        fh.write('<?xml version="1.0"?>\n<mvnx xmlns="http://www.xsens.com/mvn/mvnx" '
                 'version="4">\n<subject label="s" frameRate="60" segmentCount="1">\n'
                 '<segments><segment label="T8" id="1"/></segments>\n<frames '
                 'segmentCount="1">\n<frame index="0" ms="0" type="normal"><position>')  # fmt: skip
        chunk = "1 " * 500_000
        while fh.tell() < BIG:
            fh.write(chunk)
    cases["MVNX of one 100 MB line"] = (["replay", str(line)], line)
    joints = tmp / "joints.bvh"
    with joints.open("w") as fh:
        fh.write("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition "
                 "Zposition\n")  # fmt: skip
        for k in range(1_000_000):
            fh.write(f" JOINT j{k}\n {{\n OFFSET 0 1 0\n CHANNELS 0\n }}\n")
        fh.write(" End Site\n {\n OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.01\n"
                 "0 100 0\n1 100 0\n")  # fmt: skip
    cases["BVH with 10^6 joints"] = (["replay", str(joints), "--joint", "Chest"], None)
    for name, ft in (("tiny", "1e-300"), ("huge", "1e300")):
        p = tmp / f"ft_{name}.bvh"
        p.write_text((REAL / "walk.bvh").read_text().replace("Frame Time: 0.008333",
                                                              f"Frame Time: {ft}"))  # fmt: skip
        cases[f"BVH frame time {ft}"] = (["replay", str(p)], None)
    cases["C3D header 65 535 frames"] = (["replay", str(_c3d_65535(tmp)), "--markers",
                                          "A,B,C,D"], None)  # fmt: skip
    empty = tmp / "corpus" / "ros2_take"
    empty.mkdir(parents=True)
    (empty / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    shutil.copy(REAL / "walk.bvh", tmp / "corpus" / "walk.bvh")
    cases["evaluate: a ROS 2 bag folder without its .mcap"] = (
        ["evaluate", str(tmp / "corpus"), "--arms", "gen3lite", "--methods", "rjm"], None)
    folder = tmp / "take.mvnx"
    folder.mkdir()
    cases["a folder named take.mvnx"] = (["replay", str(folder)], None)
    return cases


def _c3d_65535(tmp: Path) -> Path:
    """A still torso's four markers for 300 frames at 100 Hz; the header's last frame then
    set to 65 535 and a block of zero padding appended (what the issue's file did)."""
    n = 300
    base = np.array([[0.0, -0.1, 1.35], [0.0, 0.1, 1.35], [-0.05, 0.0, 1.2], [-0.04, 0.05, 1.42]])
    rng = np.random.default_rng(0)
    pts = base[None] + 1e-4 * rng.standard_normal((n, 4, 3))
    path = tmp / "long.c3d"
    write_c3d_markers(path, pts, ["A", "B", "C", "D"], 100.0)
    raw = bytearray(path.read_bytes())
    raw[8:10] = struct.pack("<H", 65535)
    path.write_bytes(bytes(raw) + bytes(512))
    return path


def _answer(argv: list[str], out: Path) -> tuple[int, str, float, float]:
    """Run ``sracomp argv --out out``: exit code, stderr, wall time (s), peak RSS (MB)."""
    start = time.perf_counter()
    cmd = [sys.executable, "-m", "sracomp", *argv, "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read() if proc.stderr else ""
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, err, time.perf_counter() - start, usage.ru_maxrss / 1024


def run_files(tmp: Path) -> dict:
    """Every hostile case (see the module docstring), each judged against the baseline RSS
    of ``replay`` on the 1 MB dancer take."""
    tmp = tmp / "files"
    tmp.mkdir()
    _, _, _, base = _answer(["replay", str(REAL / "dancer_xsens_positions.csv")], tmp / "o0")
    rows = {}
    for k, (name, (argv, judged)) in enumerate(hostile(tmp).items()):
        code, err, seconds, rss = _answer(argv, tmp / f"o{k + 1}")
        lines = [ln for ln in err.splitlines() if ln.strip()]
        refused = code != 0
        one = refused and bool(lines) and re.match(r"sracomp( [\w-]+)?: error: ", lines[-1])
        size = judged.stat().st_size if judged is not None else 0
        extra = rss - base
        ok = seconds <= TIME_LIMIT and "Traceback" not in err
        ok = ok and (not refused or (code == 2 and bool(one) and len(lines[-1]) <= 620))
        if size >= 0.95 * BIG:
            ok = ok and extra * 1e6 <= 2 * size
        note = lines[-1][:160] if lines else ""
        if "65 535" in name:
            ok = ok and code == 0 and "padding frames" in err
        if "evaluate" in name:
            ok = ok and "skipped" in err and "without its data file" in err
        rows[name] = {"exit": code, "seconds": round(seconds, 1), "rss_mb": round(rss),
                      "rss_above_baseline_mb": round(extra), "size_mb": round(size / 1e6),
                      "last_line": note, "handled": bool(ok)}  # fmt: skip
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows.values()),
            "baseline_rss_mb": round(base), "rows": rows}  # fmt: skip

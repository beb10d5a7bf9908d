"""Hours cost what seconds do: ``sracomp run --simulate --log`` fed a 240 Hz MVN stream for
minutes, its memory (RSS) and skipped samples sampled along the way.

Usage: python -m benchmarks.robustness.endurance [--minutes 12] [--rate 240]
       [--against OTHER/src]

The stream is ``sracomp xsens-sim --preset sway --loop`` at ``--rate`` on loopback; every
``--every`` s the run's RSS (/proc) and its cumulative skipped samples (its status line) are
read. Printed: RSS at the start and end, its growth rate (MB/h, a least-squares line over
the samples after the first minute), and the skipped samples per 30 s at the start and the
end. ``--against``: the same run with another tree's sources, after this one's.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import ROOT, free_port


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def endurance(src: Path, minutes: float, rate: float, every: float) -> dict:
    """One run (``src``: the sources it imports) and what was sampled."""
    env = dict(os.environ, PYTHONPATH=str(src))
    port = free_port()
    log = Path(tempfile.mkdtemp(prefix="sracomp-endurance-")) / "commands.csv"
    err = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 - read at the end
    run = subprocess.Popen(
        [sys.executable, "-m", "sracomp", "run", "--listen", f"127.0.0.1:{port}", "--rate",
         str(rate), "--simulate", "--log", str(log), "--still-time", "0.3"],
        env=env, stdout=subprocess.DEVNULL, stderr=err, text=True,
    )  # fmt: skip
    sim = subprocess.Popen(
        [sys.executable, "-m", "sracomp", "xsens-sim", "--to", f"127.0.0.1:{port}", "--preset",
         "sway", "--loop", "--rate", str(rate)],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    samples: list[tuple[float, float, int]] = []  # s since start, RSS MB, skipped so far
    start = time.monotonic()
    try:
        while time.monotonic() - start < 60 * minutes:
            time.sleep(every)
            err.seek(0)
            skipped = [int(m) for m in re.findall(r"skipped (\d+)", err.read())]
            samples.append((time.monotonic() - start, _rss_mb(run.pid), max(skipped, default=0)))
            print(f"  {samples[-1][0]:6.0f} s  RSS {samples[-1][1]:6.1f} MB  skipped "
                  f"{samples[-1][2]}", file=sys.stderr)  # fmt: skip
    finally:
        sim.kill()
        run.send_signal(signal.SIGINT)
        run.wait(timeout=60)
        log.unlink(missing_ok=True)
    t, rss, skipped = (np.array(x) for x in zip(*samples, strict=True))
    late = t >= 60.0
    slope = float(np.polyfit(t[late] / 3600.0, rss[late], 1)[0]) if late.sum() >= 2 else np.nan
    per30 = np.diff(skipped) * (30.0 / np.diff(t))
    return {"rss_start_mb": float(rss[0]), "rss_end_mb": float(rss[-1]), "rss_mb_per_h": slope,
            "skipped_per_30s_first": float(per30[:2].mean()),
            "skipped_per_30s_last": float(per30[-2:].mean())}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=12.0)
    parser.add_argument("--rate", type=float, default=240.0)
    parser.add_argument("--every", type=float, default=15.0, help="sampling period (s)")
    parser.add_argument("--against", help="another tree's src/ folder, run after this one")
    args = parser.parse_args()
    trees = [("this", ROOT / "src")]
    if args.against:
        trees.append(("other", Path(args.against).resolve()))
    for name, src in trees:
        print(f"{name} ({src}): {args.minutes:g} min at {args.rate:g} Hz", file=sys.stderr)
        r = endurance(src, args.minutes, args.rate, args.every)
        print(f"{name}: RSS {r['rss_start_mb']:.1f} → {r['rss_end_mb']:.1f} MB "
              f"({r['rss_mb_per_h']:+.1f} MB/h after the first minute); skipped samples per "
              f"30 s {r['skipped_per_30s_first']:.0f} at the start, "
              f"{r['skipped_per_30s_last']:.0f} at the end")  # fmt: skip


if __name__ == "__main__":
    main()

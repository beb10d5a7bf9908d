"""Start-up time: from launching a command to its first control step, as a ratio to importing
Pinocchio, measured side by side in one run.

Usage: python -m benchmarks.timing.startup [--repeat 3] [--robot gen3lite] [--json]

Each case is a fresh ``python`` process (so every import and cache counts as a user sees it):

* ``import pinocchio``: the floor every sracomp process pays;
* ``numba floor``: ``import pinocchio, numba`` and numba's CPU target made ready (what loading
  any cached kernel does first: numba imports its NumPy support, and SciPy's BLAS with it) —
  what every process that runs a numba kernel pays before any of sracomp's own work;
* ``simulate``: ``sracomp simulate --preset ud`` until its controller has taken its first step
  (the process is told to print the time when that first call returns, and stops there);
* ``run``: ``sracomp run`` until it prints its "listening" line (set-up done, ready for the
  suit), with a free UDP port.

The posture cache is cleared before the ``cold`` rows (``SRACOMP_CACHE`` points at a fresh
folder) and kept for the ``warm`` ones.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time

FIRST_STEP = """
import os, sys, time
import sracomp.compensation.controller as c
_orig = c.CompensationController.step
def _first(self, *a, **k):
    _orig(self, *a, **k)  # the first step itself counts (kernels loaded or compiled)
    sys.stderr.write(f"FIRST_STEP {time.time()}\\n"); sys.stderr.flush(); os._exit(0)
c.CompensationController.step = _first
from sracomp.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


NUMBA_FLOOR = """
import sys
import numba, pinocchio
from numba.core.registry import cpu_target
cpu_target.target_context.refresh()
sys.stderr.write("DONE\\n")
"""


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


FLOORS = ("import pinocchio", "numba floor")


def time_until(cmd: list[str], marker: str, env: dict[str, str]) -> float:
    """Seconds from launching ``cmd`` until ``marker`` appears on its stderr."""
    start = time.time()
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env=env,
                            text=True)  # fmt: skip
    assert proc.stderr is not None
    try:
        for line in proc.stderr:
            if marker in line:
                if line.startswith("FIRST_STEP"):
                    return float(line.split()[1]) - start
                return time.time() - start
        raise RuntimeError(f"{' '.join(cmd)} ended without printing {marker!r}")
    finally:
        proc.kill()
        proc.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--robot", default="gen3lite")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    py = sys.executable
    robot = ["--robot", args.robot]
    warm_cache = tempfile.mkdtemp(prefix="sracomp-cache-")
    cases = {
        "import pinocchio": ([py, "-c", "import pinocchio, sys; sys.stderr.write('DONE\\n')"],
                             "DONE"),
        "numba floor": ([py, "-c", NUMBA_FLOOR], "DONE"),
        "simulate": ([py, "-c", FIRST_STEP, "simulate", "--preset", "ud", "--out",
                      tempfile.mkdtemp(), "--no-figure", *robot], "FIRST_STEP"),
        "run": ([py, "-m", "sracomp", "run", "--listen", "127.0.0.1:{port}", *robot],
                "listening on"),
    }  # fmt: skip
    base_env = dict(os.environ)
    # A default Python caches bytecode (__pycache__), and a user's second run imports it; an
    # environment that sets PYTHONDONTWRITEBYTECODE (this sandbox does) would make every run
    # recompile sracomp's own modules (an editable install has no .pyc from pip): ~0.2 s
    # that no user pays. Each case runs once untimed first, so the bytecode exists.
    if base_env.pop("PYTHONDONTWRITEBYTECODE", None) is not None:
        print("(PYTHONDONTWRITEBYTECODE unset for the measured processes)", file=sys.stderr)
    for cmd, marker in cases.values():
        time_until([c.replace("{port}", str(free_port())) for c in cmd], marker, base_env)
    results: dict[str, list[float]] = {}
    for rep in range(args.repeat):
        for name, (cmd, marker) in cases.items():
            for cache in ("cold", "warm"):
                if name in FLOORS and cache == "warm":
                    continue
                env = dict(base_env)
                env["SRACOMP_CACHE"] = tempfile.mkdtemp() if cache == "cold" else warm_cache
                argv = [c.replace("{port}", str(free_port())) for c in cmd]
                key = name if name in FLOORS else f"{name} ({cache} cache)"
                if cache == "warm" and rep == 0:
                    time_until(argv, marker, env)  # fill the cache once
                results.setdefault(key, []).append(time_until(argv, marker, env))
    floor = statistics.median(results["import pinocchio"])
    rows = {
        k: {"median_s": statistics.median(v), "ratio_to_import_pinocchio":
            statistics.median(v) / floor, "runs": v}
        for k, v in results.items()
    }  # fmt: skip
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"start-up to the first control step / ready line, {args.robot}, median of "
          f"{args.repeat} (fresh processes)")  # fmt: skip
    for k, r in rows.items():
        print(f"  {k:28s} {r['median_s']:7.2f} s  {r['ratio_to_import_pinocchio']:6.1f}× import")


if __name__ == "__main__":
    main()

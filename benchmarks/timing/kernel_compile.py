"""What each kernel of the control step costs to compile, on an empty kernel cache.

Usage: python -m benchmarks.timing.kernel_compile [--robot gen3lite] [--top 25] [--json]

Runs ``sracomp warm``'s three stages as it does — the halves ``prepare`` and ``solve``, then the
whole ``step`` linking them — one after the other in fresh processes sharing one empty
``NUMBA_CACHE_DIR`` (so a stage's wall time here is what it costs alone, not beside the other
half), and records numba's compile events (``numba.core.event``, kind ``numba:compile``) in
each. Per kernel: *inclusive* seconds (from its compile's start to its end, the kernels it calls
and compiles included) and *self* seconds (inclusive minus the nested compiles: its typing and
lowering, and the optimisation and machine code of its whole module, into which numba links
every kernel it calls — so a thin wrapper over a large tree costs seconds of its own). Event
times are wall-clock (a shared machine's stolen time counts); each stage's CPU time is printed
beside its wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

STAGES = ("prepare", "solve", "step")


def child(stage: str, robot: str) -> None:
    """Compile ``stage`` here and print its compile events' per-kernel times as JSON."""
    from numba.core import event

    from sracomp.app.warm import _warm_stage
    from sracomp.kinematics.arm import ArmModel

    arm = ArmModel.load(robot)
    with event.install_recorder("numba:compile") as rec:
        t0, c0 = time.perf_counter(), time.process_time()
        _warm_stage((arm, stage))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    own: dict[str, float] = {}
    incl: dict[str, float] = {}
    stack: list[list] = []  # [name, start, nested seconds]
    for ts, ev in rec.buffer:
        disp = (ev.data or {}).get("dispatcher")
        name = getattr(getattr(disp, "py_func", None), "__qualname__", "?")
        if ev.is_start:
            stack.append([name, ts, 0.0])
            continue
        name, start, nested = stack.pop()
        took = ts - start
        incl[name] = incl.get(name, 0.0) + took
        own[name] = own.get(name, 0.0) + took - nested
        if stack:
            stack[-1][2] += took
    print(json.dumps({"wall": wall, "cpu": cpu, "self": own, "incl": incl}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="gen3lite")
    parser.add_argument("--top", type=int, default=25, help="kernels listed, costliest first")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--child", choices=STAGES, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.robot)
        return
    env = dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="sracomp-numba-"))
    results = {}
    for stage in STAGES:
        print(f"compiling stage {stage} …", file=sys.stderr)
        out = subprocess.run(
            [sys.executable, __file__, "--child", stage, "--robot", args.robot],
            env=env, check=True, capture_output=True, text=True,
        ).stdout  # fmt: skip
        results[stage] = json.loads(out.strip().splitlines()[-1])
    if args.json:
        print(json.dumps(results, indent=2))
        return
    rows = [(s, k, v, results[s]["incl"][k]) for s in STAGES for k, v in results[s]["self"].items()]
    rows.sort(key=lambda r: -r[2])
    print(f"compile cost per kernel, {args.robot}, empty cache (s; stages one after the other)")
    print(f"  {'stage':8s} {'kernel':34s} {'self':>7s} {'inclusive':>10s}")
    for stage, name, own, incl in rows[: args.top]:
        print(f"  {stage:8s} {name:34s} {own:7.2f} {incl:10.2f}")
    total = 0.0
    for stage in STAGES:
        r = results[stage]
        compiling = sum(r["self"].values())
        total += compiling
        print(f"  stage {stage:8s} wall {r['wall']:6.1f} s (CPU {r['cpu']:5.1f} s), compiling "
              f"{compiling:6.1f} s in {len(r['self'])} kernels")  # fmt: skip
    print(f"  all stages: {total:.1f} s of compiling")


if __name__ == "__main__":
    main()

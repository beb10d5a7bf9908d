"""The control step of two source trees side by side: this checkout against another (e.g. the
last release), each method's p50 in alternating fresh processes, and their ratio.

Usage: python -m benchmarks.timing.step_versions --against OTHER/src [--rounds 3]
       [--steps 20000] [--arms gen3lite] [--methods rjm,ours,hqp,none]

Each round runs ``sracomp.evaluation.latency.run`` once in a process importing this tree and
once in one importing ``--against`` (``PYTHONPATH``), alternating which goes first; the table
gives the median over rounds of each p50 (µs) and the ratio this / other. Both trees must have
their kernels compiled (``sracomp warm`` with each; this script warms them first).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from benchmarks.common import ROOT

CHILD = (
    "import json, sys\n"
    "from sracomp.evaluation.latency import run\n"
    "r = run(sys.argv[1].split(','), sys.argv[2].split(','), int(sys.argv[3]))\n"
    "print(json.dumps({a['arm']: {m: t['p50'] for m, t in a['methods'].items()}"
    " for a in r['arms']}))\n"
)


def _child(src: Path, args: argparse.Namespace) -> dict[str, dict[str, float]]:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, "-c", CHILD, args.arms, args.methods, str(args.steps)],
                         env=env, capture_output=True, text=True, check=True).stdout  # fmt: skip
    return json.loads(out.strip().splitlines()[-1])


def _warm(src: Path, arms: str) -> None:
    env = dict(os.environ, PYTHONPATH=str(src))
    subprocess.run([sys.executable, "-m", "sracomp", "warm", "--arms", arms], env=env,
                   check=True, capture_output=True)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", required=True, help="the other tree's src/ folder")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--arms", default="gen3lite")
    parser.add_argument("--methods", default="rjm,ours,hqp,none")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    here, other = ROOT / "src", Path(args.against).resolve()
    if not (other / "sracomp").is_dir():
        parser.error(f"--against {args.against}: no sracomp package there")
    for src in (here, other):
        _warm(src, args.arms)
    runs: dict[str, list[dict[str, dict[str, float]]]] = {"this": [], "other": []}
    for k in range(args.rounds):
        order = [("this", here), ("other", other)]
        for name, src in order if k % 2 == 0 else order[::-1]:
            print(f"round {k + 1}: {name}", file=sys.stderr)
            runs[name].append(_child(src, args))
    rows = []
    for arm in args.arms.split(","):
        for method in args.methods.split(","):
            this = statistics.median(r[arm][method] for r in runs["this"])
            that = statistics.median(r[arm][method] for r in runs["other"])
            rows.append({"arm": arm, "method": method, "this_p50_us": this,
                         "other_p50_us": that, "ratio": this / that})  # fmt: skip
    if args.json:
        print(json.dumps({"rounds": args.rounds, "steps": args.steps, "rows": rows}, indent=2))
        return
    print(f"p50 µs, median over {args.rounds} alternating rounds of {args.steps} steps")
    print(f"{'arm':10} {'method':8} {'this':>8} {'other':>8} {'this/other':>11}")
    for r in rows:
        print(f"{r['arm']:10} {r['method']:8} {r['this_p50_us']:8.2f} {r['other_p50_us']:8.2f} "
              f"{r['ratio']:11.3f}")  # fmt: skip


if __name__ == "__main__":
    main()

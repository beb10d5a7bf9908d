"""Control-step latency: every method's controller.step against the Pinocchio floor and Pink.

Usage: python -m benchmarks.timing.step_latency [--steps 100000] [--arms gen3lite,panda] [--json]

See sracomp.evaluation.latency for what is timed and how; `sracomp bench` runs the same.
"""

from __future__ import annotations

import argparse
import json
import sys

from sracomp.evaluation.latency import DEFAULT_METHODS, format_table, run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--arms", default="gen3lite,panda")
    parser.add_argument("--methods", default=",".join(DEFAULT_METHODS))
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    args = parser.parse_args()
    report = run(
        args.arms.split(","),
        args.methods.split(","),
        args.steps,
        on_progress=lambda m: print(m, file=sys.stderr),
    )
    print(json.dumps(report, indent=2) if args.json else format_table(report))


if __name__ == "__main__":
    main()
